"""The elastic catenary against an independent MuJoCo bead chain (about 2 s of CPU for the
six cases and four chain sizes: not marked slow)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from markdown_tables import blocks

from bench.cases.bead_chain import CASES, SEGMENTS, convergence_table, format_table, settle


@pytest.fixture(scope="module")
def table():  # type: ignore[no-untyped-def]
    return convergence_table()


def test_chain_converges_at_second_order(table) -> None:  # type: ignore[no-untyped-def]
    print("\n" + format_table(table))
    assert {r.case for r in table} == {c[0] for c in CASES}
    for r in table:
        if r.segments == SEGMENTS[0]:
            continue
        # halving the segment halves h; a symmetric second-order scheme divides the error by
        # 4 (order 2) up to its h^4 term, which at N >= 20 moves the order by < 0.05
        assert abs(r.order - 2.0) < 0.05, (r.case, r.segments, r.order)


def test_table_cells_read_back_as_the_rows(table) -> None:  # type: ignore[no-untyped-def]
    """One header and one row per chain; each cell reads back as its row's number to the
    digits it prints (3 significant, 3 decimals, 3 significant in e-notation)."""
    (header, *rows), *rest = [b for b in blocks(format_table(table)) if isinstance(b, list)]
    assert not rest
    assert header[:2] == ["case", "N"]
    assert len(rows) == len(table)
    for cells, r in zip(rows, table, strict=True):
        assert cells[0] == r.case
        assert int(cells[1]) == r.segments
        got = [float(c) for c in cells[2:]]
        want = [r.error, r.order, r.richardson_error, r.relative_richardson, r.seconds]
        for g, w, half in zip(got, want, [5e-3, 5e-4, 5e-3, 5e-3, 5e-4], strict=True):
            if math.isnan(w):
                assert math.isnan(g)
            elif half == 5e-4:  # fixed decimals: half a unit of the last digit
                assert abs(g - w) <= half, (cells, r)
            else:  # significant digits: half a unit of the last one, relative
                assert abs(g - w) <= half * abs(w), (cells, r)


def test_richardson_agrees_with_end_forces(table) -> None:  # type: ignore[no-untyped-def]
    last = [r for r in table if r.segments == SEGMENTS[-1]]
    assert len(last) == len(CASES) >= 5
    for r in last:
        # (4 F(80) - F(40)) / 3 leaves the h^4 term, about 1e-8 of the force at N = 80 here;
        # 1e-6 relative is the agreement asked of the model, with that margin
        assert r.relative_richardson < 1e-6, (r.case, r.relative_richardson)


def test_first_reference_case_errors() -> None:
    # A separate implementation measured the largest component of the chain's force error
    # at B as 0.090 N (N = 10) and 0.022 N (N = 20) for l = 1.01 x chord, EA = 1e5 N,
    # w = 5 N/m; they are discretisation errors, so they must agree to their 2 digits.
    from cdrpm_ref.sag.catenary import end_forces

    b = np.array([2.0, 0.5, 1.0])
    length = 1.01 * float(np.linalg.norm(b))
    exact, _ = end_forces(np.zeros(3), b, length, 1e5, 5.0)
    for n, want in ((10, 0.090), (20, 0.022)):
        res = settle(np.zeros(3), b, length, 1e5, 5.0, n)
        err = float(np.max(np.abs(res.force_b - exact)))
        assert math.isclose(err, want, rel_tol=0.03), (n, err)
        # the chain's ends carry its whole weight w l, to the residual left on the beads
        np.testing.assert_allclose(
            res.force_a + res.force_b, [0.0, 0.0, -5.0 * length], rtol=0, atol=1e-7
        )


def test_segments_cannot_push() -> None:
    # a segment shorter than its rest length l/N is in the spring's dead band: no force
    import mujoco

    from bench.cases.bead_chain import chain_xml

    b = np.array([1.0, 0.0, 0.0])
    model = mujoco.MjModel.from_xml_string(chain_xml(np.zeros(3), b, 2.0, 1e5, 1.0, 2))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    # the bead starts on an arc, each segment 1e-4 longer than its 1 m rest length: a pull
    # of k * 1e-4 m = 2e5 N/m * 1e-4 m = 20 N per segment, along the segments
    assert np.all(data.ten_length > 1.0)
    assert np.linalg.norm(data.qfrc_passive) > 1.0
    # the bead moved to the chord's middle (qpos is its offset from its body's position):
    # both segments 0.5 m long
    data.qpos[:] = np.array([0.5, 0.0, 0.0]) - model.body_pos[1]
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.ten_length, [0.5, 0.5], atol=1e-12)
    # both compressed (0.5 m < 1 m): the springs give nothing, exactly
    assert np.all(data.qfrc_passive == 0.0)


def test_bad_chain_input() -> None:
    from cdrpm_ref import CdrpmError

    with pytest.raises(CdrpmError, match="^segments: "):
        settle(np.zeros(3), np.ones(3), 2.0, 1e5, 1.0, 1)
    with pytest.raises(CdrpmError, match="^weight_per_length: "):
        settle(np.zeros(3), np.ones(3), 2.0, 1e5, 0.0, 10)
