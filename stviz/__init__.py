"""stviz: the 3D space-time view and editor of group motions (drawing and
interaction only; the numerics are in `solver`)."""
