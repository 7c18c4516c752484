"""swarmcap.batch: many runs at once, scheduled through Dask ``distributed``.

Submodules (imported on use): ``schedule`` (``local``, ``dask-local:N`` or a scheduler
address: tasks submitted with retries, results gathered as they finish) and ``session``
(every trial of a session tracked with one configuration, a summary table).  The paper's
grid is :mod:`swarmcap.evaluate.experiment`.
"""

__all__ = ["schedule", "session"]
