"""Streaming pipeline: stages, named programs switchable at run time, per-stage timing."""
