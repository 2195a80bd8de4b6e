"""The model: the problem schema (hands, fingers, objects, options), statuses, deadlines, the
methods registry and the controls. Imports only planner.geometry."""
