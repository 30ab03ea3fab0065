"""The live view: a telemetry hub the daemon's core publishes to, a local web server
(starlette on uvicorn, in a thread of its own) and the page (plain JS, no build step,
every asset served from this package). `eeec run --ui`, `eeec bench --realtime --ui`,
`eeec view RUN.csv`; docs/ui.md."""
