"""Saved policies: the fail-fast checks of checkpoint and relay paths (``files``), the relay's resumable state
(``relay_state``: ``policies/<gait>/state.pt``) and a runner that resumes from either (``runner``).

Below the evaluation and the relay's hand-over, above the learner (``amp``) and the env: the learner writes and
reads its own ``model_<it>.pt``; the relay folder is a format of this floor, not of the learner.
"""
