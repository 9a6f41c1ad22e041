"""Helpers for checking the app from outside: the browser harness (:mod:`.browser`) that the
test suite and the benchmarks in ``bench/`` share (installed with the app, so both import it
as ``wbmc.app.testing.browser`` without editing ``sys.path``)."""
