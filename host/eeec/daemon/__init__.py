"""The `eeec run` daemon: percept builder, actuation, link supervision and the main loop."""
