"""The generated files follow the definition, and the schema hash tracks what matters on the wire."""
from __future__ import annotations

import dataclasses
import re

import pytest

from eeec import protocol


def test_generated_files_are_up_to_date(run_generator):
    res = run_generator("--check")
    assert res.returncode == 0, res.stderr


def test_check_fails_and_names_the_stale_files(tmp_path, protocol_dir, run_generator):
    PROTOCOL = protocol_dir
    text = (PROTOCOL / "messages.toml").read_text()
    changed = text.replace('{ name = "front_mm",     type = "u16", unit = "mm" }',
                           '{ name = "front_mm",     type = "u16", unit = "cm" }')
    assert changed != text
    (tmp_path / "m.toml").write_text(changed)
    res = run_generator("--check", "--definition", str(tmp_path / "m.toml"))
    assert res.returncode == 1
    assert "eeec_protocol.h" in res.stderr and "_generated.py" in res.stderr


def test_banner_on_every_generated_file(protocol_dir):
    PROTOCOL, REPO = protocol_dir, protocol_dir.parent
    for path in [PROTOCOL / "generated" / "eeec_protocol.h", PROTOCOL / "generated" / "golden_vectors.h",
                 PROTOCOL / "generated" / "eeec_protocol_reflect.h", REPO / "host" / "eeec" / "protocol" / "_generated.py"]:
        assert "DO NOT EDIT" in path.read_text().splitlines()[0], path


def test_schema_hash_ignores_docs_but_not_units(tmp_path, protocol_dir, generator):
    PROTOCOL, gen = protocol_dir, generator
    base = gen.load()
    text = (PROTOCOL / "messages.toml").read_text()
    reworded = text.replace('doc = "Who sent a frame', 'doc = "The sender of a frame')
    assert reworded != text
    (tmp_path / "doc.toml").write_text(reworded)
    assert gen.load(tmp_path / "doc.toml").hash32 == base.hash32
    # which board takes a key is not on the wire either (the other board answers unknown_key)
    owner = text.replace('value = 3, board = "thalamus"', 'value = 3, board = "motor"')
    assert owner != text
    (tmp_path / "owner.toml").write_text(owner)
    assert gen.load(tmp_path / "owner.toml").hash32 == base.hash32
    unit = text.replace('unit = "mm/s"', 'unit = "cm/s"')
    (tmp_path / "unit.toml").write_text(unit)
    assert gen.load(tmp_path / "unit.toml").hash32 != base.hash32
    assert base.hash32 == protocol.SCHEMA_HASH
    assert base.hash16 == protocol.SCHEMA_HASH16 == protocol.SCHEMA_HASH & 0xFFFF


@pytest.mark.parametrize("edit, needle", [
    (('id = 0x02\nname = "Heartbeat"', 'id = 0x01\nname = "Heartbeat"'), "duplicate"),
    (('type = "SonarStatus" },\n  { name = "left_status"', 'type = "SonarStatuz" },\n  { name = "left_status"'), "SonarStatuz"),
    (('level = 3, intensity_permille = 640 }', 'level = 7, intensity_permille = 640 }'), "level=7"),
    (('name = "median_window",            value = 3, board = "thalamus"',
      'name = "median_window",            value = 3, board = "thalamos"'), "ConfigKey.median_window: board = 'thalamos'"),
])
def test_bad_definition_is_refused_with_the_place_named(tmp_path, edit, needle, protocol_dir, run_generator):
    PROTOCOL = protocol_dir
    text = (PROTOCOL / "messages.toml").read_text()
    assert edit[0] in text
    (tmp_path / "bad.toml").write_text(text.replace(edit[0], edit[1], 1))
    res = run_generator("--check", "--definition", str(tmp_path / "bad.toml"))
    assert res.returncode == 2
    assert needle in res.stderr


def test_readme_message_table_matches_the_python_module(protocol_dir):
    PROTOCOL = protocol_dir
    readme = (PROTOCOL / "README.md").read_text()
    rows = re.findall(r"^\| 0x([0-9A-F]{2}) \| (\w+) \| (\d+) \|", readme, re.M)
    assert {(int(i, 16), n, int(s)) for i, n, s in rows} == {(c.ID, c.__name__, c.SIZE) for c in protocol.MESSAGES.values()}


def test_decoder_counters_match_the_link_counters_message(protocol_dir):
    """The board reports its decoder counters in LinkCounters: same names on both sides."""
    from eeec.protocol.codec import DecoderCounters
    PROTOCOL = protocol_dir
    decoder = {f.name for f in dataclasses.fields(DecoderCounters)} - {"bytes_in"}
    message = {f.name for f in dataclasses.fields(protocol.LinkCounters)}
    assert decoder <= message
    header = (PROTOCOL / "cpp" / "eeec_decoder.h").read_text()
    cpp = set(re.findall(r"uint32_t (\w+);", header.split("struct DecoderCounters")[1].split("};")[0]))
    assert cpp == decoder
