"""Warp kernels of the skating environment, installed as ``newton_skate.kernels``.

``layout`` holds the plain facts without Warp (counts, observation and AMP frame layouts, filter constant, command
modes, curriculum entries) that the gait configs and the learner read. Then one module per concern, in data-flow
order: ``math`` (conventions, quaternion helpers, device counters),
``frame`` (the env's per-world input structs), ``filters``, ``observations``, ``reward_state``, ``curriculum``,
``rewards``, ``amp``, ``terminations``, ``commands``. Each module docstring states its API and layout tables;
``tests/kernels/test_pipeline.py`` shows the launch order the env uses in one control step.
"""
