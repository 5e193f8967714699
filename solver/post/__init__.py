"""Paper §6, the postprocess of an edited motion: collision avoidance between
individuals and with obstacles (``collisions``, ``obstacles``), time warping
(``timewarp``), resampling to a frame rate (``resample``) and the pipeline
that runs them in order (``postprocess``).  Numerics only: no files, no
scenes; the modules load on import of each (this package imports none)."""
