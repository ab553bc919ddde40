"""What every experiment runs on: typed configs, run folders, traces, sweeps and their
executors, figures, Rerun recordings and input checks. Nothing here knows an experiment."""
