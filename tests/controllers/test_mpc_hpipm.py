"""The direct hpipm OCP QP solver of the MPC (controllers._hpipm) against independent solvers.

- random OCP-structured QPs (first stage without states, as the MPC's fixed ``x_0``), with
  input boxes and general constraints active, give the exact solution to 1e-8 (measured
  ≤ 2e-10): the KKT solution (numpy) on the active set that HiGHS's active-set QP solver
  finds on the assembled sparse QP;
- a QP with a singular (rank-deficient, positive semi-definite) state Hessian, like the
  MPC's (the quaternion's norm direction costs nothing), is solved by the classical Riccati
  recursion (``ric_alg=0``) to the same 1e-8 (measured 8e-12);
- without active inequalities the solution equals the KKT solution from numpy (1e-9,
  measured 1e-15);
- the solver is reusable: solving QP a, then b, then a again reproduces a exactly;
- bad arguments raise ValueError naming the value.
"""

import casadi as ca
import numpy as np
import pytest

from controllers._hpipm import HpipmOCP, available, stage_layout

pytestmark = pytest.mark.skipif(not available()[0], reason=f"hpipm shim unavailable: {available()[1]}")

N, NX, NU, NG = 6, 4, 2, 1
DIMS = ([0] + [NX] * N, [NU] * N + [0], [0] + [NG] * N)


def random_qp(seed, box=0.3, gbox=1.0, singular_q=False):
    rng = np.random.default_rng(seed)
    blocks = {}
    for name, k, (r, c) in stage_layout(*DIMS):
        if name in ("A", "B"):
            v = 0.5 * rng.normal(size=(r, c))
        elif name in ("Q", "R"):
            m = rng.normal(size=(r, r if not (singular_q and name == "Q") else max(r - 1, 0)))
            v = m @ m.T + (0.0 if singular_q and name == "Q" else 1.0) * np.eye(r)
        elif name == "S":
            v = np.zeros((r, c)) if singular_q else 0.1 * rng.normal(size=(r, c))
        elif name == "lbu":
            v = np.full((r, c), -box)
        elif name == "ubu":
            v = np.full((r, c), box)
        elif name == "lg":
            v = np.full((r, c), -gbox)
        elif name == "ug":
            v = np.full((r, c), gbox)
        elif name == "b":  # small drift keeps every random instance feasible
            v = 0.1 * rng.normal(size=(r, c))
        else:
            v = rng.normal(size=(r, c))
        blocks[(name, k)] = v
    data = np.concatenate([blocks[(n, k)].ravel(order="F") for n, k, _ in stage_layout(*DIMS)])
    return blocks, data


def assembled(blocks):
    """The same QP over w = [u_0, x_1, u_1, ..., x_N] as sparse-QP matrices."""
    nx, nu, ng = DIMS
    off, o = [], 0
    for k in range(N + 1):
        off.append(o)
        o += nx[k] + nu[k]
    nv = o
    H, g = np.zeros((nv, nv)), np.zeros(nv)
    lbx, ubx = np.full(nv, -np.inf), np.full(nv, np.inf)
    rows, lba, uba = [], [], []
    for k in range(N + 1):
        ix = slice(off[k], off[k] + nx[k])
        iu = slice(off[k] + nx[k], off[k] + nx[k] + nu[k])

        def b(name, k=k):
            return blocks[(name, k)]

        H[ix, ix] += b("Q")
        H[iu, iu] += b("R")
        H[iu, ix] += b("S")
        H[ix, iu] += b("S").T
        g[ix] += b("q").ravel()
        g[iu] += b("r").ravel()
        lbx[iu], ubx[iu] = b("lbu").ravel(), b("ubu").ravel()
        if k < N:
            row = np.zeros((nx[k + 1], nv))
            row[:, ix], row[:, iu] = b("A"), b("B")
            row[:, off[k + 1]:off[k + 1] + nx[k + 1]] = -np.eye(nx[k + 1])
            rows.append(row)
            lba += list(-b("b").ravel())
            uba += list(-b("b").ravel())
        if ng[k]:
            row = np.zeros((ng[k], nv))
            row[:, ix], row[:, iu] = b("C"), b("D")
            rows.append(row)
            lba += list(b("lg").ravel())
            uba += list(b("ug").ravel())
    return H, g, np.vstack(rows), np.array(lba), np.array(uba), lbx, ubx


def kkt_solution(H, g, Ae, be):
    """Minimiser of ½wᵀHw + gᵀw subject to Ae w = be (numpy, the KKT system)."""
    kkt = np.block([[H, Ae.T], [Ae, np.zeros((len(be), len(be)))]])
    return np.linalg.solve(kkt, np.concatenate([-g, be]))[:H.shape[0]]


def reference_solution(blocks):
    """HiGHS (active-set QP) finds the active set; the exact solution is then the KKT
    solution with those constraints held as equalities. Returns it and the active count."""
    H, g, A, lba, uba, lbx, ubx = assembled(blocks)
    qp = ca.conic("ref", "highs", {"h": ca.DM(H).sparsity(), "a": ca.DM(A).sparsity()},
                  {"highs": {"output_flag": False}})
    w = np.asarray(qp(h=H, g=g, a=A, lba=lba, uba=uba, lbx=lbx, ubx=ubx)["x"]).ravel()
    assert qp.stats()["success"]
    rows, rhs, n_active = [], [], 0
    for i, (lo, hi) in enumerate(zip(lba, uba, strict=True)):
        for bound in {lo, hi}:
            if abs(A[i] @ w - bound) < 1e-7:
                rows.append(A[i])
                rhs.append(bound)
                n_active += lo != hi
    for i in np.flatnonzero(np.isfinite(lbx)):
        for bound in (lbx[i], ubx[i]):
            if abs(w[i] - bound) < 1e-7:
                rows.append(np.eye(len(w))[i])
                rhs.append(bound)
                n_active += 1
    return kkt_solution(H, g, np.array(rows), np.array(rhs)), n_active


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_matches_the_exact_solution_with_active_constraints(seed):
    blocks, data = random_qp(seed)
    ref, n_active = reference_solution(blocks)
    assert n_active >= 1  # the comparison covers active inequalities
    solver = HpipmOCP(*DIMS, tol=1e-10)
    step = solver.solve(data).copy()
    assert solver.status == "SUCCESS" and 0 < solver.iterations < 50
    np.testing.assert_allclose(step, ref, atol=1e-8)


def test_singular_state_hessian_with_classical_riccati():
    blocks, data = random_qp(4, singular_q=True)
    assert min(np.linalg.eigvalsh(blocks[("Q", N)])) < 1e-12  # rank-deficient Q
    ref, n_active = reference_solution(blocks)
    assert n_active >= 2
    solver = HpipmOCP(*DIMS, tol=1e-10, ric_alg=0)
    np.testing.assert_allclose(solver.solve(data), ref, atol=1e-8)
    assert solver.status == "SUCCESS"


def test_unconstrained_equals_kkt_solution():
    blocks, data = random_qp(5, box=1e6, gbox=1e6)
    H, g, A, lba, uba, _, _ = assembled(blocks)
    eq = lba == uba
    ref = kkt_solution(H, g, A[eq], lba[eq])
    solver = HpipmOCP(*DIMS, tol=1e-12)
    np.testing.assert_allclose(solver.solve(data), ref, atol=1e-9)


def test_reuse_across_problems():
    (_, a), (_, b) = random_qp(6), random_qp(7)
    solver = HpipmOCP(*DIMS)
    first = solver.solve(a).copy()
    solver.solve(b)
    np.testing.assert_array_equal(solver.solve(a), first)


def test_bad_arguments():
    with pytest.raises(ValueError, match="mode"):
        HpipmOCP(*DIMS, mode="fast")
    with pytest.raises(ValueError, match="N\\+1"):
        HpipmOCP([0, 4], [2, 0, 0], [0, 1])
    solver = HpipmOCP(*DIMS)
    with pytest.raises(ValueError, match=str(solver.n_data)):
        solver.solve(np.zeros(solver.n_data - 1))
    with pytest.raises(ValueError, match="float64"):
        solver.solve(np.zeros(solver.n_data, dtype=np.float32))
