"""Reproduction of the paper: one function per study, its figures, the report and
the paper-vs-model claims."""
