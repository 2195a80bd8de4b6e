"""The solvers: the plan facade, the methods (planner.solve.backends), the mixed-integer models,
the exact catalog of one finger and the approach's search. Every answer is judged by planner.check."""
