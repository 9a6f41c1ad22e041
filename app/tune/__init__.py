"""``wbmc tune``: the paper's "repeatable procedure for tuning the weight of the attractors", on
Ray Tune. :mod:`~wbmc.app.tune.spec` reads and checks a spec, :mod:`~wbmc.app.tune.trial` scores one
setting (headless, no Ray), :mod:`~wbmc.app.tune.runner` runs the search on Ray and
:mod:`~wbmc.app.tune.report` writes the results."""
