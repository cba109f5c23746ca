"""Running things: one run (runner), an experiment's variants (experiment), a grid
(sweep), the worker pool (executor), output locks, stop signals, quick verdicts."""
