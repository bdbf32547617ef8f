"""Elastic cables: the unilateral spring-damper law, the modes about an equilibrium, fixed steps
for stiff cables and the compiled fixed-step RK4 (SI units, frame A)."""
