"""Mutation testing of the safety code: the firmware logic (own C++ driver) and the daemon (mutmut)."""
