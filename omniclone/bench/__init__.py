"""OmniBench: the stratified suite, its procedural generator, the runner, metrics, reports and external-policy adapters."""
