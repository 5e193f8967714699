"""The scene layer: a scene file's document and what is done with it, above
the numerical core (which never imports it).

``schema``          the one validator of scene documents -> ``Scene``
``document``        load / save TOML scene files (and the older ``[[edits]]`` list)
``layer``           the constraint layer: (individual, frame) <-> graph vertex
``replay``          sources -> composition -> constraints -> postprocess
``measures``        the measured numbers of one replay (the review's metrics)
``crowd_measures``  PedPy's crowd measures of a replay (density, speed, flow)
"""
