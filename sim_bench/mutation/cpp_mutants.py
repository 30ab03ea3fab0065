"""Mutants of a C++ source: a small tokenizer and the mutation operators.

Mull (the maintained C++ mutation tool) does not install from Debian or PyPI, so the firmware
logic is mutated here, at the source level: comments, string/char literals and preprocessor
lines are never touched; each mutant is one token (or one statement) changed.

Operators (the classic set, as Mull and mutmut name them):
  rel_boundary  <  <-> <=,  >  <-> >=
  rel_negate    == <-> !=,  <  -> >=,  >  -> <=,  <= -> >,  >= -> <
  logical       && <-> ||;  unary ! removed
  arith         binary + <-> -,  += <-> -=,  ++ <-> --
  const         an integer literal n -> n+1 and n-1 (0 -> 1)
  bool          true <-> false (covers return-value mutants of the bool functions)
  delete        an expression statement (an assignment or a call) removed
"""
from __future__ import annotations

import re
from dataclasses import dataclass

_TOKEN = re.compile(r"""
    (?P<ws>\s+)
  | (?P<comment>//[^\n]*|/\*.*?\*/)
  | (?P<string>"(?:\\.|[^"\\\n])*"|'(?:\\.|[^'\\\n])*')
  | (?P<number>0[xX][0-9a-fA-F]+[uUlL]*|\d+\.\d*(?:[eE][+-]?\d+)?[fFlL]?|\d+[uUlL]*)
  | (?P<ident>[A-Za-z_]\w*)
  | (?P<op><<=|>>=|->|\+\+|--|&&|\|\||<=|>=|==|!=|<<|>>|\+=|-=|\*=|/=|%=|&=|\|=|\^=|::|[-+*/%<>=!&|^~?:;,.(){}\[\]\#])
""", re.VERBOSE | re.DOTALL)

_CASTS = {"static_cast", "reinterpret_cast", "const_cast", "dynamic_cast", "template"}
_TYPE_WORDS = {"const", "static", "constexpr", "auto", "bool", "char", "short", "int", "long", "unsigned",
               "signed", "float", "double", "void", "struct", "class", "enum", "typedef", "using", "namespace",
               "return", "break", "continue", "goto", "case", "default", "if", "else", "for", "while", "do",
               "switch", "volatile", "inline", "extern", "friend", "public", "private", "protected"}
_BINARY_LEFT = {"ident", "number", ")", "]"}   # a +/- after these is binary


@dataclass(frozen=True)
class Token:
    kind: str      # number, ident, op
    text: str
    start: int
    end: int


@dataclass(frozen=True)
class Mutant:
    path: str          # relative to the repository
    line: int
    col: int
    operator: str
    original: str      # the text replaced
    replacement: str
    start: int         # offsets in the source
    end: int

    @property
    def id(self) -> str:
        return f"{self.path}:{self.line}:{self.col}:{self.operator}:{self.original}->{self.replacement}"

    def apply(self, source: str) -> str:
        assert source[self.start:self.end] == self.original, "source changed since the mutants were listed"
        return source[:self.start] + self.replacement + source[self.end:]

    def mutated_line(self, source: str) -> str:
        """The mutated source line, stripped (what the report shows)."""
        text = self.apply(source)
        ls = text.rfind("\n", 0, self.start) + 1
        le = text.find("\n", self.start + len(self.replacement))
        return " ".join(text[ls:le if le >= 0 else len(text)].split())


def tokenize(source: str) -> list[Token]:
    """The code tokens (no comments, strings or preprocessor lines)."""
    out: list[Token] = []
    pos = 0
    line_start = True       # only whitespace since the last newline
    n = len(source)
    while pos < n:
        if line_start and source[pos] == "#":
            # a preprocessor line, with its continuations
            end = pos
            while True:
                nl = source.find("\n", end)
                if nl < 0:
                    end = n
                    break
                if source[nl - 1] == "\\":
                    end = nl + 1
                    continue
                end = nl
                break
            pos = end
            continue
        m = _TOKEN.match(source, pos)
        if m is None:
            raise ValueError(f"cannot tokenize at offset {pos}: {source[pos:pos + 20]!r}")
        kind = m.lastgroup
        text = m.group()
        if kind == "ws":
            if "\n" in text:
                line_start = True
        else:
            line_start = False
            if kind != "comment" and kind != "string":
                out.append(Token("op" if kind == "op" else kind, text, m.start(), m.end()))
        pos = m.end()
    return out


def _template_brackets(tokens: list[Token]) -> set[int]:
    """Indices of < and > that open/close template arguments (static_cast<T>, template<...>)."""
    skip: set[int] = set()
    for i, t in enumerate(tokens):
        if t.text == "<" and i > 0 and tokens[i - 1].text in _CASTS:
            depth = 0
            for j in range(i, len(tokens)):
                if tokens[j].text == "<":
                    depth += 1
                elif tokens[j].text == ">":
                    depth -= 1
                    if depth == 0:
                        skip.update((i, j))
                        break
                elif tokens[j].text == ">>" and depth >= 2:
                    depth -= 2
                    skip.add(i)
                    if depth == 0:
                        break
    return skip


def _function_body_spans(tokens: list[Token]) -> list[tuple[int, int]]:
    """Token index spans [open, close] of function bodies: a { right after ) or ) const."""
    spans: list[tuple[int, int]] = []
    i = 0
    while i < len(tokens):
        t = tokens[i]
        if t.text == "{":
            prev = tokens[i - 1].text if i else ""
            prev2 = tokens[i - 2].text if i > 1 else ""
            is_body = prev == ")" or (prev in ("const", "override", "noexcept") and prev2 == ")")
            # constructor initialiser list: ) : a_(x), b_(y) {  -> the { follows a ) as well
            if is_body:
                depth = 0
                for j in range(i, len(tokens)):
                    if tokens[j].text == "{":
                        depth += 1
                    elif tokens[j].text == "}":
                        depth -= 1
                        if depth == 0:
                            spans.append((i, j))
                            i = j
                            break
        i += 1
    return spans


def _int_plus(text: str, delta: int) -> str | None:
    m = re.fullmatch(r"(0[xX][0-9a-fA-F]+|\d+)([uUlL]*)", text)
    if m is None:
        return None
    digits, suffix = m.groups()
    value = int(digits, 16) if digits[:2].lower() == "0x" else int(digits, 10)
    new = value + delta
    if new < 0:
        return None
    if digits[:2].lower() == "0x":
        return f"0x{new:X}{suffix}"
    return f"{new}{suffix}"


_REL = {"<": [("rel_boundary", "<="), ("rel_negate", ">=")],
        ">": [("rel_boundary", ">="), ("rel_negate", "<=")],
        "<=": [("rel_boundary", "<"), ("rel_negate", ">")],
        ">=": [("rel_boundary", ">"), ("rel_negate", "<")],
        "==": [("rel_negate", "!=")],
        "!=": [("rel_negate", "==")]}
_SWAP = {"&&": ("logical", "||"), "||": ("logical", "&&"),
         "+=": ("arith", "-="), "-=": ("arith", "+="), "++": ("arith", "--"), "--": ("arith", "++"),
         "true": ("bool", "false"), "false": ("bool", "true")}


def _kind_of(t: Token) -> str:
    return t.kind if t.kind in ("ident", "number") else t.text


def mutants(source: str, path: str) -> list[Mutant]:
    """Every mutant of one source file, in source order."""
    tokens = tokenize(source)
    template = _template_brackets(tokens)
    line_starts = [0] + [m.end() for m in re.finditer("\n", source)]

    def where(offset: int) -> tuple[int, int]:
        lo, hi = 0, len(line_starts) - 1
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if line_starts[mid] <= offset:
                lo = mid
            else:
                hi = mid - 1
        return lo + 1, offset - line_starts[lo] + 1

    out: list[Mutant] = []

    def add(op: str, start: int, end: int, repl: str) -> None:
        line, col = where(start)
        out.append(Mutant(path, line, col, op, source[start:end], repl, start, end))

    for lo, hi in _function_body_spans(tokens):
        stmt_start = lo + 1
        for i in range(lo + 1, hi):
            t = tokens[i]
            prev = tokens[i - 1]
            if t.text in _REL and i not in template:
                for op, repl in _REL[t.text]:
                    add(op, t.start, t.end, repl)
            elif t.text in _SWAP:
                op, repl = _SWAP[t.text]
                add(op, t.start, t.end, repl)
            elif t.text == "!":
                add("logical", t.start, t.end, "")
            elif t.text in ("+", "-") and _kind_of(prev) in _BINARY_LEFT:
                add("arith", t.start, t.end, "-" if t.text == "+" else "+")
            elif t.kind == "number":
                for delta in (1, -1):
                    repl = _int_plus(t.text, delta)
                    if repl is not None:
                        add("const", t.start, t.end, repl)
            # statement deletion: an expression statement that starts after ; { or }
            if t.text in (";", "{", "}"):
                if t.text == ";" and stmt_start < i:
                    _maybe_delete(tokens, stmt_start, i, add)
                stmt_start = i + 1
    out.sort(key=lambda m: (m.start, m.operator, m.replacement))
    return out


def _maybe_delete(tokens: list[Token], first: int, semi: int, add) -> None:
    head = tokens[first]
    if head.kind != "ident" and head.text not in ("++", "--", "*"):
        return
    if head.text in _TYPE_WORDS:
        return
    body = tokens[first:semi]
    # a declaration "Type name ..." (two identifiers in a row, or Type<...> name) is not deleted
    if len(body) >= 2 and body[0].kind == "ident" and body[1].kind == "ident":
        return
    texts = [t.text for t in body]
    if "(" in texts and texts.index("(") > 0 and any(t.kind == "ident" for t in body[:1]) \
            and ("=" not in texts):
        pass  # a call statement
    elif not any(x in texts for x in ("=", "+=", "-=", "|=", "&=", "++", "--", "<<=", ">>=")):
        return
    add("delete", head.start, tokens[semi].end, ";")
