"""The 3D space-time scene of a group motion graph (drawing only, no numerics).

The ground plane is x, y in metres; the vertical axis is time: a vertex of
plane (sample) s sits at z = times[s] * time_scale.  One :class:`SpaceTimeBuilder`
adds every actor to a given PyVista plotter and serves the interactive editor
(stviz/view), off-screen shots (stviz/shot.py) and scripted reviews alike:

* stacked time planes (outlines) and a time axis labelled in seconds;
* the graph: vertices as pickable points drawn as spheres, coloured by
  individual or by group (connected piece), formation edges in each plane and
  motion edges between planes;
* trajectories as space-time tubes, original (blue) and edited (white), with a
  legend; either can be hidden;
* obstacles (circles, polygons) extruded along time, semi-transparent;
* markers for pinned, dragged, selected and picked vertices;
* a highlighted time plane with small upright glyphs for the individuals
  present at that time.

:meth:`SpaceTimeBuilder.update` moves the graph to new (V,) positions by writing
the existing meshes' points in place (one shared point array for vertices,
formation edges, motion edges and the edited tubes' centre lines), so a live
drag never rebuilds a mesh.  :meth:`SpaceTimeBuilder.set_interactive` switches the
two heavy representations (sphere impostors, tube geometry) to points and
lines while a drag is in progress: the software rasteriser of a machine
without a GPU draws those several times faster.

The package: options (constants, DrawOptions), builder (SpaceTimeBuilder, made
of) meshes, axes, state (time, hover, markers), visibility (options, level of
detail, slices) and camera.
"""
from stviz.choices import COLOUR_BY, PRESETS, SHOW

from .builder import SpaceTimeBuilder
from .options import (MAX_PLANES, TUBES_UP_TO, LOD_INDIVIDUALS, BACKGROUND, ORIGINAL_RGB, EDITED_RGB, EDGE_RGB, MOTION_EDGE_RGB, PLANE_RGB, HIGHLIGHT_RGB, OBSTACLE_RGB, MARKER_RGB, AXES_RGB, MIN_PERSON_PX, FIT_MARGIN_PX, TOP_RESERVED, MARKER_SIZE, PALETTE, DrawOptions, nice_step, nice_range)

__all__ = ['AXES_RGB', 'BACKGROUND', 'COLOUR_BY', 'DrawOptions', 'EDGE_RGB', 'EDITED_RGB', 'FIT_MARGIN_PX', 'HIGHLIGHT_RGB', 'LOD_INDIVIDUALS', 'MARKER_RGB', 'MARKER_SIZE', 'MAX_PLANES', 'MIN_PERSON_PX', 'MOTION_EDGE_RGB', 'OBSTACLE_RGB', 'ORIGINAL_RGB', 'PALETTE', 'PLANE_RGB', 'PRESETS', 'SHOW', 'SpaceTimeBuilder', 'TOP_RESERVED', 'TUBES_UP_TO', 'nice_range', 'nice_step']
