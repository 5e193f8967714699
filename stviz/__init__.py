"""stviz: the 3D space-time view and editor of group motions (drawing only;
the numerics live in the `solver` package)."""
__version__ = "0.1.0"
