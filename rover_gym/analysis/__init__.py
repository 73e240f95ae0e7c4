"""What is derived from the model, without an environment.

- :mod:`~rover_gym.analysis.steady_state`: Newton steady-state solvers (sections 3.3, 3.4, 4.2)
- :mod:`~rover_gym.analysis.feasibility`: whether the steady states along a path exist, their
  friction margin and stability (the benchmark's certificate of a case)
- :mod:`~rover_gym.analysis.figures`: the paper's figures regenerated from the model
"""
