"""taskseq from Python: load a task script, step its runner — on the built-in simulation or
inside your own loop (a MuJoCo or PyBullet simulation, a robot's driver) — and edit its
stack while it runs.

    import taskseq
    plan = taskseq.load("scripts/experiment_c.task")
    runner = plan.runner()
    while runner.running:
        for event in runner.step():
            print(event)
"""

from ._native import (  # noqa: F401
    Diagnostic,
    Event,
    Plan,
    Runner,
    TaskseqError,
    __version__,
    load,
    loads,
)

__all__ = ["Diagnostic", "Event", "Plan", "Runner", "TaskseqError", "load", "loads", "__version__"]
