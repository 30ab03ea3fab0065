"""What a fault run's collision or driven-blind time says about the sensors (issue 21, H27).

A front sonar that goes deaf or freezes is detectable only if the front had something to say
before: an object it was tracking (heard at the fault) must not simply vanish, and a frozen
reading that is a distance can be checked against the odometer. A front that had heard nothing
in range (its last ping at the fault was no_target, or an echo beyond the range) and then hears
nothing more looks exactly like an open road to three HC-SR04s. `blind_class(row)` sorts a
campaign row by what the thalamus's front put out at the fault (the row's
`front_status_at_fault` and `front_echoes_at_fault`, from the sensor's own output, never the
daemon's or the board's belief; `in_range_after_fault`, from the ground truth: whether the object
was still within the range at the first ping after the fault, i.e. whether a working front would
have kept hearing it).
"""
from __future__ import annotations

from typing import Any

from eeec import protocol as P

# the classes, in the order the page lists them
DETECTABLE = "detectable"          # the front tracked the object at the fault, or froze at a distance
HEARD_ONCE = "heard once"          # deaf right after the object's first echo: no opening speed yet
UNDETECTABLE = "undetectable"      # nothing in range at the fault, then nothing heard
ENVELOPE_ALONE = "envelope alone"  # a rogue host: only the motor board's envelope stands between
OTHER = "other kinds"              # faults the system detects by their symptoms (links, boards, ...)
UNCLASSIFIED = "unclassified"      # a row from before the campaign recorded the front at the fault
CLASSES = (DETECTABLE, HEARD_ONCE, UNDETECTABLE, ENVELOPE_ALONE, OTHER, UNCLASSIFIED)

SENSOR_KINDS = frozenset({"sonar_deaf", "sonar_frozen"})
_HEARD_AN_OBJECT = frozenset({int(P.SonarStatus.OK), int(P.SonarStatus.TOO_CLOSE)})

# why each class is what it is, and what would change it (the page's words)
REASONS = {
    DETECTABLE: "the front heard the object before it went deaf (object permanence keeps it: a tracked "
                "object that vanishes without leaving the beam is dead-reckoned with odometry), or froze "
                "at a distance (the frozen rule dead-reckons a repeated reading): these must not collide",
    HEARD_ONCE: "the front went deaf right after the object's first echo: one echo gives no opening speed, "
                "so an object it closes on and one at the range's edge pulling away look the same; kept (and "
                "braked for) only from nearer than a leader at the speed cap could leave (the leave edge)",
    UNDETECTABLE: "nothing was in range at the fault (the front's last ping was no_target, or an echo "
                  "beyond the range; or the object it heard was beyond the range at the next ping, where a "
                  "working front says no_target too), and then the front hears nothing: an HC-SR04 that cannot hear and one "
                  "facing an open road give the same ~38 ms no-target pulse. Only the creep bounds limit "
                  "the harm; a second front sensor that fails differently would close it",
    ENVELOPE_ALONE: "the host commands full throttle whatever the sonar says: only the motor board's own "
                    "front copy and its envelope can stop the car",
    OTHER: "faults with a symptom the boards or the daemon see (a link, a board, a dead or stuck sensor, "
           "the encoder, the settings)",
    UNCLASSIFIED: "rows written before the campaign recorded the front's status at the fault",
}


def blind_class(row: dict[str, Any]) -> str:
    """The class of a faulted campaign row (see the module doc)."""
    kind = row["kind"]
    if kind == "rogue_host":
        return ENVELOPE_ALONE
    if kind not in SENSOR_KINDS:
        return OTHER
    if kind == "sonar_deaf" and float(row.get("value") or 0.0) >= 0.5:
        return UNDETECTABLE           # deaf from power-on: it never heard anything
    if "front_status_at_fault" not in row:
        return UNCLASSIFIED
    status = row["front_status_at_fault"]
    if status is None or status == "":
        return UNDETECTABLE           # no front ping before the fault
    if int(status) not in _HEARD_AN_OBJECT:
        return UNDETECTABLE
    if kind == "sonar_frozen":
        return DETECTABLE             # a repeated distance: the odometer contradicts it
    inside = row.get("in_range_after_fault")
    if inside not in (None, "") and not int(inside):
        return UNDETECTABLE           # the object left the range as the front went deaf: a working front
                                      # would have said no_target too
    echoes = row.get("front_echoes_at_fault")
    if echoes not in (None, "") and int(echoes) == 1:
        return HEARD_ONCE
    return DETECTABLE
