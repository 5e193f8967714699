"""The names the view and the commands offer (no imports: the CLI's parser uses them)."""

SHOW = ("original", "edited", "both")            # which trajectories are drawn
COLOUR_BY = ("individual", "group", "clip")      # what the vertex colours tell apart
PRESETS = ("iso", "top", "side", "slice", "plan")  # camera presets
