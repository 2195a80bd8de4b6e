"""Batch work: the runner (local processes or a Dask cluster), sweeps, the catalog job, the
self-intersection atlas and the hand design."""
