"""The studies layer: the one case runner for every batch (in this process, a Dask LocalCluster or
a scheduler address) and the crash-safe Zarr stores batches write into.  It knows nothing of
gears: a case is anything with ``run()``."""
