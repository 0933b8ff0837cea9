"""The runner training and evaluation build: ``SkateRunner`` that also resumes from a relay folder.

``SkateRunner`` (the learner, ``amp/runner.py``) loads its own ``model_<it>.pt``; a relay folder
(``policies/<gait>``) or its ``state.pt`` is a format of this floor (``relay_state.py``), so the dispatch between
the two lives here.
"""

from __future__ import annotations

from pathlib import Path

from newton_skate.amp.runner import SkateRunner
from newton_skate.checkpoints.relay_state import is_relay_state, load_relay_state


class ResumableRunner(SkateRunner):
    """``SkateRunner`` whose ``load_checked`` also takes a relay folder or ``state.pt``."""

    def load_checked(self, path: str | Path, load_cfg: dict | None = None) -> dict:
        """Load a checkpoint file or a relay folder/state file (``policies/<gait>``, ``state.pt``) after checking
        that it exists and matches this run's gait and observation layout."""
        if is_relay_state(path):
            return load_relay_state(self, path, load_cfg=load_cfg)
        return super().load_checked(path, load_cfg=load_cfg)
