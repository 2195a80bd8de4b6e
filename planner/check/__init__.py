"""The checks: contact forces, the exact verifier, grasp quality, the result types and the
approach's certificate. Imports only planner.model and planner.geometry."""
