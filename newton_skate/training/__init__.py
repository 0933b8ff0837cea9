"""Training: where ``train.py``'s work is done (``train.py`` in this package): check the arguments, build env +
learner + reference data, resume (a checkpoint or a relay folder), learn, export, hand over to the relay.

The top floor of the package (docs/architecture.md): it composes ``env/``, ``amp/``, ``motion/``,
``checkpoints/`` and ``relay/``; nothing in the package imports it.
"""
