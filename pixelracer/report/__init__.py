"""`pixelracer report`: one static HTML file of a run, a study or a scenario, that opens offline.

- `pixelracer.report.build`: what a report of each kind holds (`build_report`, `write_report`);
- `pixelracer.report.figures`: its figures as bytes (training curves, leaderboards, a lap's GIF);
- `pixelracer.report.html`: the page (sections, tables, figures as data URIs; no scripts, no
  external resources).

It sits on top of the analysis layer; see docs/report.md.
"""
from .build import Options, Target, build_report, classify, write_report

__all__ = ["Options", "Target", "build_report", "classify", "write_report"]
