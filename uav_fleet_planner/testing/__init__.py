"""Test doubles for what the runtime talks to, used by tests and benchmarks, imported by nothing at run time."""
