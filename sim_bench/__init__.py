"""Virtual bench: vehicle physics, sonar model, road users, board emulations and the simavr harness."""

from sim_bench import compiled as _compiled

# the hot modules' compiled copies, where built and of the current source (sim_bench.compiled)
_compiled.install()
