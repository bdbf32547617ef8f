"""Compiled kernels: batched closed loops (numba), vectorised across samples, and the reference
model with its explicit right-hand side compiled (SI units, frame A)."""
