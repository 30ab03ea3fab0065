"""Virtual bench: vehicle physics, sonar model, road users, board emulations and the simavr harness."""
