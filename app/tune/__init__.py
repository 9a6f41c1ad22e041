"""``wbmc tune``: the paper's "repeatable procedure for tuning the weight of the attractors", on
Ray Tune. :mod:`~app.tune.spec` reads and checks a spec, :mod:`~app.tune.trial` scores one
setting (headless, no Ray), :mod:`~app.tune.runner` runs the search on Ray and
:mod:`~app.tune.report` writes the results."""
