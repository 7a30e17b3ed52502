"""Backend plugins: one module or subpackage (scip, cpsat) per backend, named as it is registered."""
