"""What the service computes: the worker tasks, the job kinds, the job service and results."""
