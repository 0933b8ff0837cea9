"""Training relay: a policy trained over many short GPU chunks, each resuming from ``policies/<gait>/``.

``state.py`` (the resumable state), ``evaluation.py`` (the fast hand-over evaluation), ``handover.py`` (state +
ONNX + evaluation + progress.csv row), ``warp_cache.py`` (carry Warp's kernel cache between machines),
``__main__.py`` (``python -m newton_skate.relay handover|show|evaluate|pack-cache|unpack-cache``).
"""
