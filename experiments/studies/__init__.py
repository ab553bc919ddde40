"""The experiments, one module or package each: a typed config, a run function that writes a
run folder, and the figures and recordings of that experiment."""
