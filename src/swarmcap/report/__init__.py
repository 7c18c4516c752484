"""swarmcap.report: what a run looks like.

Submodules (imported on use): ``overlay`` (the body drawn over the camera images),
``plots`` (trajectories and joint-angle curves) and ``html`` (the run's ``report.html``).
"""

__all__ = ["html", "overlay", "plots"]
