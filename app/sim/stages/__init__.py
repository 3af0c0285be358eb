"""The stages of the pipeline (:mod:`app.sim.pipeline`), one module per stage: sense,
extract, estimate, laws, act. A new capability is a new class in one of them."""
