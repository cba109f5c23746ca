"""The compiled (numba) path of the hierarchical controller: one function per step of
the reference (`pidexp.control.projections`, `tasks`, `estimator`, `prediction`,
`contact_qp`), under the same name, and the controller that runs them
(`pidexp.control.fast.controller.FastHierarchicalController`).

This package's __init__ imports nothing, so that any of its modules can be imported
alone (the shared linear algebra by `pidexp.control.qp_solvers`)."""
