"""Benchmarks (``gcs bench tables|plants|speed``): figures printed, never asserted in tests."""
