"""The studies built on the engine: measurements, sweeps, the paper's figures.

Everything here drives the engine (:mod:`orchestrator`) through its public API: a scenario,
:class:`orchestrator.core.changes.Changes` for each run, the components found by role
(:mod:`orchestrator.core.roles`). The engine never imports a study.
"""
