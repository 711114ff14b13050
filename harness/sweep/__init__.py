"""Parameter sweeps and the shipped studies, run on Dask (``mbss sweep``).

* :mod:`harness.sweep.spec` - the sweep spec (TOML, data only) and its points in spec order;
* :mod:`harness.sweep.validate` - the spec checked against its scenarios and FMUs;
* :mod:`harness.sweep.engine` - the points on a Dask cluster, streamed to a results folder;
* :mod:`harness.sweep.store` - that folder: results.csv (resumable), results.parquet;
* :mod:`harness.sweep.metrics` - the numbers of one point;
* :mod:`harness.sweep.studies` - the shipped studies for a report: sections, verdicts, a
  coarse run (built on :mod:`~harness.sweep.analysis`, :mod:`~harness.sweep.headlines`,
  :mod:`~harness.sweep.figures`, :mod:`~harness.sweep.claims` and the exact sampled-data loops
  of the linear plant, :mod:`~harness.sweep.zoh`);
* :mod:`harness.sweep.throughput` - throughput and per-point overhead (a benchmark, not a test).
"""
