"""The window's 2D overlays: the status lines, the key help, the hint, the
rubber band of a box selection."""
from __future__ import annotations

import textwrap

from vtkmodules.vtkCommonCore import vtkPoints
from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
from vtkmodules.vtkRenderingCore import vtkActor2D, vtkPolyDataMapper2D, vtkTextRenderer

FONT = "courier"           # VTK's embedded arial draws [ ] as ( ); courier keeps the columns
INFO_FONT_SIZE = 8         # the status lines: this size always (long text wraps, not shrinks)
INFO_MAX_LINES = 6         # ... and is cut after this many lines
MARGIN_PX = 6

HELP = """\
left-drag vertex   move it in its time plane (the selection moves along)
shift-click / shift-drag   add to the selection / box select
ctrl-drag vertex   move its whole clip
p  pin / unpin picked or selected     x  release picked or selected
i  select the individual              l  select the plane
/  find an individual by id (type it, Enter)
z / y  undo / redo        s  save        q or Esc  quit (asks once if unsaved)
[ ]  previous / next plane    space  play / pause    + / -  faster / slower
1 iso   2 top   3 side   4 time slice   5 plan (the crowd at one moment)
o / e  original / edited tubes   g  edges   t  planes   f  fade with time
C  colour by individual, group or clip   r  reset the camera   h  this help
a  path: clicks put points on the plane shown, Enter ends, Backspace, Esc
   (followers: the selection, the picked vertex's group, or everyone);
   drag a path's handle to move its point; click one, then x: remove the path
clips: k split group (selection)   K split in time here   d duplicate
       m merge all    j stitch two
E  add / remove the formation edge of two selected vertices (one plane)
   the slider top right prunes formation edges longer than L metres
n  reach on / off (outside it the motion is held)   , .  its seconds -/+
   < >  its metres -/+   (the picked pin or drag takes it too)
postprocess: c collisions   w collisions + time warp + resampling   (Esc cancels)"""


class Overlays:
    """Text overlays and the rubber band on `plotter`."""

    def __init__(self, plotter, title=None, reserved_right=lambda: 0.0):
        pl = plotter
        self.plotter = pl
        self.reserved_right = reserved_right      # () -> the fraction of the width the legend takes
        self.help = pl.add_text(HELP, position=(0.01, 0.86), viewport=True, font_size=8, font=FONT,
                                color=(0.9, 0.9, 0.9), name="help", render=False)
        self.help.prop.SetVerticalJustificationToTop()     # under the time label and slider
        self.help.SetPosition(0.01, 0.86)
        self.help.prop.background_color = (0.05, 0.05, 0.07)
        self.help.prop.background_opacity = 0.85
        self.help.SetVisibility(False)
        self.hint = pl.add_text((title + "    " if title else "") + "h: keys",
                                position="upper_right", font_size=8, color=(0.7, 0.7, 0.75),
                                name="hint", render=False)
        self.info = pl.add_text("", position=(MARGIN_PX, MARGIN_PX), font_size=INFO_FONT_SIZE,
                                font=FONT, color=(0.95, 0.95, 0.95), name="info", render=False)
        self.info.prop.SetVerticalJustificationToBottom()
        self.text = ""
        pts = vtkPoints()
        pts.SetNumberOfPoints(4)
        cells = vtkCellArray()
        cells.InsertNextCell(5)
        for i in (0, 1, 2, 3, 0):
            cells.InsertCellPoint(i)
        band = vtkPolyData()
        band.SetPoints(pts)
        band.SetLines(cells)
        mapper = vtkPolyDataMapper2D()
        mapper.SetInputData(band)
        self.band = band
        self.band_actor = vtkActor2D()
        self.band_actor.SetMapper(mapper)
        self.band_actor.GetProperty().SetColor(0.1, 0.95, 0.95)
        self.band_actor.GetProperty().SetLineWidth(1.5)
        self.band_actor.SetVisibility(False)
        pl.renderer.AddViewProp(self.band_actor)

    def columns(self) -> int:
        """Characters per status line: the width left of the legend, in the
        status font (monospaced) at its fixed size."""
        key = (self.plotter.window_size[0], self.reserved_right(), self.info.prop.GetFontSize())
        if getattr(self, "_cols", (None,))[0] != key:       # measured once per size (drags call this)
            box = [0] * 4
            vtkTextRenderer().GetBoundingBox(self.info.prop, "M" * 40, box,
                                              self.plotter.render_window.GetDPI())
            char = max((box[1] - box[0] + 1) / 40, 1.0)
            w = key[0] * (1.0 - key[1]) - 2 * MARGIN_PX
            self._cols = (key, max(int(w // char), 16))
        return self._cols[1]

    def wrap(self, text: str) -> str:
        """`text` wrapped to the status width; after INFO_MAX_LINES lines, cut with '...'."""
        cols = self.columns()
        lines = []
        for para in str(text).split("\n"):
            lines += textwrap.wrap(para, cols, break_on_hyphens=False) or [""]
        if len(lines) > INFO_MAX_LINES:
            last = lines[INFO_MAX_LINES - 1]
            lines = lines[:INFO_MAX_LINES - 1] + [last[:cols - 4] + " ..."]
        return "\n".join(lines)

    def set_info(self, text: str) -> None:
        self.text = text
        self.info.SetInput(self.wrap(text))

    def toggle_help(self) -> bool:
        on = not self.help.GetVisibility()
        self.help.SetVisibility(on)
        self.hint.SetVisibility(not on)
        return on

    def draw_band(self, x0, y0, x1, y1) -> None:
        pts = self.band.GetPoints()
        for i, (px, py) in enumerate(((x0, y0), (x1, y0), (x1, y1), (x0, y1))):
            pts.SetPoint(i, px, py, 0)
        pts.Modified()
        self.band_actor.SetVisibility(True)

    def hide_band(self) -> None:
        self.band_actor.SetVisibility(False)
