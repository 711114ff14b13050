"""mbss harness: scenarios, a fixed-step co-simulation master on fmpy, CSV, plots and a CLI.

The pieces, each usable from Python (the CLI ``mbss`` is a thin layer over them):

* :func:`harness.scenario.load_scenario` - a validated :class:`~harness.scenario.Scenario`;
* :func:`harness.session.simulate` - run it, get one :class:`~harness.result.SimulationResult`;
* :class:`harness.session.Session` - the FMUs instantiated once, then many runs with other
  parameters and start values, reset between them (sweeps, benchmarks);
* :func:`harness.result.write_csv`, :func:`harness.plot.plot_result`,
  :func:`harness.summary.summarize`, :func:`harness.expect.check_expectation` and the
  reference check :func:`harness.check.check_result` - all take that one result type.
"""
