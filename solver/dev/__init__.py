"""For developers: synthetic motions (``synth``), solve timings (``bench``)
and the paper's Fig. 6 panels (``figures``).  Nothing of the core imports it."""
