"""Parameter sweeps on Dask and their result tables."""
