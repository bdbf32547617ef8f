"""cdrpm-bench: the validation bench around :mod:`cdrpm_ref`, with its scenarios, engines
(reference, MuJoCo, Pinocchio), stored results and report; SI units, radians.
"""
