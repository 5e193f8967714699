"""Scripted scene reviews (`stviz review`): run scenes, measure, judge, draw,
and write report.html + metrics.json.  See run.py for the review file."""
from .run import folders, load_review, review_scene, run_review, slug_of  # noqa: F401
