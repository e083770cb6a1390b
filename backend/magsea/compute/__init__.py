"""Where sweeps and optimisations run: the local process pool or a Dask cluster
(``magsea[dask]``), and the columnar (Parquet) files of large results. Sits beside
``bench`` and ``db``; imports the core only."""
