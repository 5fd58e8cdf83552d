"""Benchmark suites run by `stereoslam bench SUITE`; each module exposes run(ctx) -> SuiteResult."""
