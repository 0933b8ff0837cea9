"""Training relay: a policy trained over many short GPU chunks, each resuming from ``policies/<gait>/``.

``evaluation.py`` (the fast hand-over evaluation), ``handover.py`` (state +
ONNX + evaluation + progress.csv row), ``warp_cache.py`` (carry Warp's kernel cache between machines),
``__main__.py`` (``python -m newton_skate.relay handover|show|evaluate|pack-cache|unpack-cache``). The resumable
state itself (``state.pt``) is a saved format one floor down, ``newton_skate/checkpoints/relay_state.py``, so that
the evaluation can load a relay folder without importing the hand-over.
"""
