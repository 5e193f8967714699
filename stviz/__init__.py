"""stviz: the 3D space-time view and editor of group motions (drawing and
interaction only; the numerics are in `solver`)."""


def show(scene, **kw):
    """The editor on `scene` (a path or a Session) in a Jupyter cell: see
    stviz.serve.notebook.show (needs stviz[serve])."""
    from stviz.serve.notebook import show as _show
    return _show(scene, **kw)
