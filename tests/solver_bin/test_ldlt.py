"""The driver's sparse LDLᵀ (solver_bin/src/ldlt.cpp): alone through bin/ldltcheck against numpy on
KKT-shaped matrices (solution, inertia, singularity, the zero-diagonal order), and inside Ipopt with
``linear_solver=ldlt`` on the classic problems."""
from __future__ import annotations

import resource
import subprocess

import numpy as np
import pytest

from problems import PROBLEMS
from sb_common import FIXTURES, SOLVER_DIR, run, solve


@pytest.fixture(scope="module")
def ldltcheck(driver):
    exe = SOLVER_DIR / "bin" / "ldltcheck"
    assert exe.is_file()
    return exe


KERNELS = ["simplicial", "supernodal"]


def run_sequence(exe, matrices, ordering="amd", kernel="auto"):
    """Run ldltcheck on matrices ``[(rows, cols, vals, n, rhs), ...]``, factorized in turn by one object;
    per matrix its words: status and numbers, then the solution."""
    lines = []
    for rows, cols, vals, n, rhs in matrices:
        lines += [f"{n} {len(rows)}"] + [f"{int(r)} {int(c)} {float(v)!r}" for r, c, v in zip(rows, cols, vals)]
        lines += [repr(float(b)) for b in rhs]
    out = subprocess.run([str(exe), ordering, kernel], input="\n".join(lines) + "\n", capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    words, results = out.stdout.split(), []
    for *_, n, _ in matrices:
        size = 3 if words[0] == "singular" else 6 + n
        results.append(words[:size])
        words = words[size:]
    assert not words
    return results


def run_ldltcheck(exe, rows, cols, vals, n, rhs, ordering="amd", kernel="auto"):
    """Run ldltcheck on one matrix; returns its words: status and numbers, then the solution."""
    return run_sequence(exe, [(rows, cols, vals, n, rhs)], ordering, kernel)[0]


def solution(words):
    return np.array([float(w) for w in words[6:]])


def factor(exe, rows, cols, vals, n, rhs, kernel="auto"):
    """Run ldltcheck; returns ("ok", negatives, x) or ("singular", rank, None)."""
    words = run_ldltcheck(exe, rows, cols, vals, n, rhs, kernel=kernel)
    if words[0] == "singular":
        return "singular", int(words[1]), None
    return "ok", int(words[1]), solution(words)


def triplets(A, rng, duplicates=True):
    """Entries of symmetric A as triplets from either triangle, some split into two summed parts."""
    rows, cols, vals = [], [], []
    for i, j in zip(*np.nonzero(np.tril(A) != 0)):
        r, c = (i, j) if rng.random() < 0.5 else (j, i)
        v = A[i, j]
        if duplicates and rng.random() < 0.3:
            part = rng.normal()
            rows += [r, r]
            cols += [c, c]
            vals += [part, v - part]
        else:
            rows.append(r)
            cols.append(c)
            vals.append(v)
    for i in range(len(A)):          # Ipopt always lists the diagonal, zero or not
        if A[i, i] == 0:
            rows.append(i)
            cols.append(i)
            vals.append(0.0)
    return rows, cols, vals


def kkt(rng, nx, m, density):
    """[[H, Jᵀ], [J, 0]] with a random sparse indefinite H and a full-row-rank sparse J: the zero
    diagonal of the multiplier rows is what the order has to work around."""
    H = rng.normal(size=(nx, nx)) * (rng.random((nx, nx)) < density)
    H = (H + H.T) / 2
    np.fill_diagonal(H, rng.normal(size=nx))
    J = rng.normal(size=(m, nx)) * (rng.random((m, nx)) < max(density, 2.0 / nx))
    J[np.arange(m), rng.choice(nx, m, replace=False)] = 1.0 + rng.random(m)
    return np.block([[H, J.T], [J, np.zeros((m, m))]])


def draw(seed):
    """The random KKT matrix of one seed, with the generator to continue from."""
    rng = np.random.default_rng(seed)
    nx = int(rng.integers(2, 60))
    m = int(rng.integers(1, nx))
    return rng, kkt(rng, nx, m, density=rng.uniform(0.02, 0.3))


def regular(eig):
    return np.min(np.abs(eig)) >= 1e-8 * np.max(np.abs(eig))


@pytest.mark.parametrize("seed", range(40))
@pytest.mark.parametrize("kernel", KERNELS)
def test_kkt_solution_and_inertia_match_numpy(ldltcheck, kernel, seed):
    rng, A = draw(seed)
    eig = np.linalg.eigvalsh(A)
    if not regular(eig):
        pytest.skip("numerically singular draw")    # inertia would not be well defined
    b = rng.normal(size=len(A))
    status, neg, x = factor(ldltcheck, *triplets(A, rng), len(A), b, kernel=kernel)
    assert status == "ok"
    assert neg == int(np.sum(eig < 0))
    assert np.linalg.norm(A @ x - b) <= 1e-8 * np.linalg.norm(A, 1) * np.linalg.norm(x) + 1e-10


def test_enough_kkt_draws_are_regular():
    """The skip above must stay rare, or the test above checks little."""
    assert sum(regular(np.linalg.eigvalsh(draw(seed)[1])) for seed in range(40)) >= 35


@pytest.mark.parametrize("kernel", KERNELS)
def test_zero_diagonal_first_in_natural_order_is_delayed(ldltcheck, kernel):
    """[[0, 1], [1, 1]] has a zero first pivot in any order that starts with node 0: the order must put
    node 1 first (the plain up-looking factorization would divide by zero)."""
    status, neg, x = factor(ldltcheck, [0, 1, 1], [0, 0, 1], [0.0, 1.0, 1.0], 2, [1.0, 3.0], kernel=kernel)
    assert status == "ok" and neg == 1
    assert x == pytest.approx([2.0, 1.0])


@pytest.mark.parametrize("kernel", KERNELS)
def test_two_by_two_pivot_needed_is_reported_singular(ldltcheck, kernel):
    """[[0, 1], [1, 0]] has no LDLᵀ with 1×1 pivots in any order.  The solver says "singular", and
    Ipopt then adds δ_w to the Hessian block and -δ_c to the multiplier block, after which 1×1
    pivots exist (a quasi-definite matrix factorizes in every order)."""
    status, rank, _ = factor(ldltcheck, [0, 1, 1], [0, 0, 1], [0.0, 1.0, 0.0], 2, [1.0, 1.0], kernel=kernel)
    assert status == "singular"
    status, neg, x = factor(ldltcheck, [0, 1, 1], [0, 0, 1], [1e-8, 1.0, -1e-8], 2, [1.0, 1.0], kernel=kernel)
    assert status == "ok" and neg == 1
    assert x == pytest.approx([1.0, 1.0], rel=1e-6)


@pytest.mark.parametrize("kernel", KERNELS)
def test_pure_constraint_block_is_singular(ldltcheck, kernel):
    """A multiplier row with no entries at all: the matrix is singular, and says so."""
    A = np.array([[2.0, 0.0], [0.0, 0.0]])
    status, rank, _ = factor(ldltcheck, [0, 1], [0, 1], [2.0, 0.0], 2, [1.0, 1.0], kernel=kernel)
    assert status == "singular" and rank == np.linalg.matrix_rank(A)


# Regular, with a zero diagonal at node 0; in its first order the pivot of a node with a non-zero
# diagonal cancels exactly (found by search over small integer matrices).
CANCELLING = np.array([[0.0, 0.0, -1.0, 1.0], [0.0, -1.0, -1.0, -1.0], [-1.0, -1.0, 1.0, 0.0], [1.0, -1.0, 0.0, -1.0]])


@pytest.mark.parametrize("kernel", KERNELS)
def test_cancelling_pivot_triggers_reorder(ldltcheck, kernel):
    """A node whose diagonal is non-zero but whose pivot cancels exactly in the first order: the solver
    re-orders with that node delayed (a second order) and still factorizes the (regular) matrix."""
    A = CANCELLING
    b = np.array([1.0, 2.0, 3.0, 4.0])
    words = run_ldltcheck(ldltcheck, *triplets(A, np.random.default_rng(0), duplicates=False), 4, b, kernel=kernel)
    assert words[0] == "ok" and int(words[5]) == 2
    assert int(words[1]) == int(np.sum(np.linalg.eigvalsh(A) < 0))
    assert A @ solution(words) == pytest.approx(b)


@pytest.mark.parametrize("kernel", KERNELS)
def test_values_after_a_reorder_keep_the_new_order(ldltcheck, kernel):
    """One pattern, values changing as between Ipopt's iterations: the cancelling matrix makes the
    second factorization re-order, the one after it factorizes in that order (no further order), and
    every solution and inertia is the matrix's own."""
    rows, cols, _ = triplets(CANCELLING, np.random.default_rng(0), duplicates=False)
    rng = np.random.default_rng(3)
    shifted = [CANCELLING + np.diag(np.where(np.diag(CANCELLING) != 0, rng.uniform(0.2, 0.4, 4), 0.0)) for _ in range(2)]
    matrices = [shifted[0], CANCELLING, shifted[1]]
    b = np.array([1.0, 2.0, 3.0, 4.0])
    results = run_sequence(ldltcheck, [(rows, cols, A[rows, cols], 4, b) for A in matrices], kernel=kernel)
    assert [words[0] for words in results] == ["ok"] * 3
    assert [int(words[5]) for words in results] == [1, 2, 2]
    for A, words in zip(matrices, results):
        assert int(words[1]) == int(np.sum(np.linalg.eigvalsh(A) < 0))
        assert A @ solution(words) == pytest.approx(b)


def test_a_new_pattern_is_ordered_for_itself(ldltcheck):
    """The same object given a second pattern of the same size orders that pattern afresh: its factor
    has the entries it has when it comes first, and solves its own system."""
    first, second = (kkt(np.random.default_rng(seed), 60, 30, density=0.08) for seed in (21, 22))
    rng = np.random.default_rng(5)
    b = rng.normal(size=len(first))
    after, = run_sequence(ldltcheck, [(*triplets(first, rng), len(first), b), (*triplets(second, rng), len(second), b)])[1:]
    alone = run_ldltcheck(ldltcheck, *triplets(second, rng), len(second), b)
    assert after[0] == alone[0] == "ok"
    assert int(after[2]) == int(alone[2])
    assert np.linalg.norm(second @ solution(after) - b) <= 1e-8 * np.linalg.norm(b)


@pytest.mark.parametrize("kernel", KERNELS)
def test_large_sparse_kkt(ldltcheck, kernel):
    """Without pivoting for stability the solve loses some digits on a large indefinite matrix; one
    step of iterative refinement (Ipopt does it on the whole KKT system) recovers them."""
    rng = np.random.default_rng(7)
    A = kkt(rng, 400, 250, density=0.01)
    b = rng.normal(size=len(A))
    entries = triplets(A, rng)
    status, neg, x = factor(ldltcheck, *entries, len(A), b, kernel=kernel)
    assert status == "ok"
    assert neg == int(np.sum(np.linalg.eigvalsh(A) < 0))
    assert np.linalg.norm(A @ x - b) <= 1e-5 * np.linalg.norm(b)
    _, _, dx = factor(ldltcheck, *entries, len(A), b - A @ x, kernel=kernel)
    assert np.linalg.norm(A @ (x + dx) - b) <= 1e-11 * np.linalg.norm(b)


def block_arrow(rng, blocks, size, border):
    """Dense symmetric diagonal blocks coupled to a dense border, every diagonal entry of either sign
    and larger than the rest of its row (so every order has stable 1×1 pivots): the blocks and the
    border become wide supernodes, whose panels are factorized in blocks, with triangular solves for
    the rows below and products for the updates."""
    n = blocks * size + border
    A = np.zeros((n, n))
    for k in range(blocks):
        rows = np.r_[k * size:(k + 1) * size, blocks * size:n]
        A[np.ix_(rows, rows)] = rng.normal(size=(len(rows), len(rows)))
    A = (A + A.T) / 2
    dominance = np.abs(A).sum(axis=1)
    np.fill_diagonal(A, rng.choice([-1.0, 1.0], n) * (1.5 + rng.random(n)) * dominance)
    return A


@pytest.mark.parametrize("ordering", ["amd", "metis", "auto"])
def test_wide_supernodes_match_numpy(ldltcheck, ordering):
    rng = np.random.default_rng(11)
    A = block_arrow(rng, blocks=4, size=40, border=70)
    b = rng.normal(size=len(A))
    words = run_ldltcheck(ldltcheck, *triplets(A, rng), len(A), b, ordering, "supernodal")
    assert words[0] == "ok"
    negatives, supernodes, widest = int(words[1]), int(words[3]), int(words[4])
    x = solution(words)
    assert widest >= 70 and 0 < supernodes <= 10
    assert negatives == int(np.sum(np.linalg.eigvalsh(A) < 0))
    assert np.linalg.norm(A @ x - b) <= 1e-12 * np.linalg.norm(b)


def matrix_lines(A, rng, b):
    rows, cols, vals = triplets(A, rng)
    return ([f"{len(A)} {len(rows)}"] + [f"{int(r)} {int(c)} {float(v)!r}" for r, c, v in zip(rows, cols, vals)]
            + [repr(float(x)) for x in b])


def on_threads(exe, lines, threads, ordering):
    """ldltcheck's output and the threads each matrix ran on, the supernodal kernel asked for ``threads``."""
    out = subprocess.run([str(exe), ordering, "supernodal", str(threads)], input="\n".join(lines) + "\n",
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout, [int(line.split()[2]) for line in out.stderr.splitlines()]


def cancelling_pair():
    """Two unknowns whose second pivot cancels exactly ([[1, 1], [1, 1]]): a matrix of its own
    elimination subtree that is singular in any order."""
    return np.ones((2, 2))


@pytest.mark.parametrize("ordering", ["amd", "metis"])
def test_two_threads_factorize_exactly_as_one(ldltcheck, ordering):
    """Sixteen dense blocks on a dense border: the blocks are subtrees the two threads deal out
    between them, the border a supernode whose updates and panel they share.  Every digit of the
    solution is the one thread's (each entry is computed by the same operations in the same
    order), and both match numpy; with singular pieces in two subtrees, both threads report the
    same first failed pivot."""
    rng = np.random.default_rng(13)
    A = block_arrow(rng, blocks=16, size=40, border=160)
    b = rng.normal(size=len(A))
    lines = matrix_lines(A, rng, b)
    (one, used_one), (two, used_two) = (on_threads(ldltcheck, lines, t, ordering) for t in (1, 2))
    assert used_one == [1] and used_two == [2]
    assert one == two
    words = one.split()
    assert words[0] == "ok" and int(words[1]) == int(np.sum(np.linalg.eigvalsh(A) < 0))
    assert np.linalg.norm(A @ solution(words) - b) <= 1e-12 * np.linalg.norm(b)

    n = len(A)
    singular = np.zeros((n + 4, n + 4))
    singular[:n, :n] = A
    singular[n:n + 2, n:n + 2] = singular[n + 2:, n + 2:] = cancelling_pair()
    lines = matrix_lines(singular, rng, np.ones(n + 4))
    (one, _), (two, used) = (on_threads(ldltcheck, lines, t, ordering) for t in (1, 2))
    assert one.split()[0] == "singular" and one == two and used == [2]


def test_automatic_kernel_is_supernodal_on_dense_blocks(ldltcheck):
    """Blocks that make a factorization of 2e7 multiply-adds get the supernodal kernel."""
    rng = np.random.default_rng(12)
    A = block_arrow(rng, blocks=6, size=60, border=200)
    b = rng.normal(size=len(A))
    words = run_ldltcheck(ldltcheck, *triplets(A, rng, duplicates=False), len(A), b)
    assert words[0] == "ok" and int(words[3]) > 0
    x = solution(words)
    assert np.linalg.norm(A @ x - b) <= 1e-12 * np.linalg.norm(b)


def test_sparse_kkt_gets_the_simplicial_kernel(ldltcheck):
    """A banded KKT system (a chain's tridiagonal Hessian, constraints on neighbouring pairs) takes
    few multiply-adds: the automatic kernel is the simplicial one."""
    rng = np.random.default_rng(7)
    nx, m = 400, 250
    H = np.diag(rng.normal(size=nx)) + np.diag(rng.normal(size=nx - 1), 1)
    J = np.zeros((m, nx))
    J[np.arange(m), np.arange(m)] = 1.0
    J[np.arange(m), np.arange(m) + 1] = rng.normal(size=m)
    A = np.block([[H + np.triu(H, 1).T, J.T], [J, np.zeros((m, m))]])
    words = run_ldltcheck(ldltcheck, *triplets(A, rng), len(A), np.ones(len(A)))
    assert words[0] == "ok" and int(words[3]) == 0


def grid_kkt(rng, side, constraints, regularized):
    """A KKT system of more than 20,000 rows: a grid's diagonally dominant Hessian and constraints
    on random neighbouring pairs, their diagonal zero or, ``regularized``, -1e-3 (Ipopt's δ_c)."""
    n = side * side
    grid = np.arange(n).reshape(side, side)
    edges = np.concatenate([np.stack([grid[:, :-1].ravel(), grid[:, 1:].ravel()], 1),
                            np.stack([grid[:-1, :].ravel(), grid[1:, :].ravel()], 1)])
    lines = [f"{i} {i} {4.5 + rng.random()!r}" for i in range(n)] + [f"{b} {a} -1.0" for a, b in edges]
    for k, (a, b) in enumerate(edges[rng.choice(len(edges), constraints, replace=False)]):
        lines += [f"{n + k} {a} 1.0", f"{n + k} {b} {-1.0 - rng.random()!r}",
                  f"{n + k} {n + k} {-1e-3 if regularized else 0.0}"]
    return [f"{n + constraints} {len(lines)}"] + lines + ["1.0"] * (n + constraints)


def entries_in_l(exe, lines, ordering):
    out = subprocess.run([str(exe), ordering], input="\n".join(lines) + "\n", capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    words = out.stdout.split()
    assert words[0] == "ok"
    return int(words[2])


def grid_lines(side, dims):
    """A grid Laplacian's matrix of ``side**dims`` rows (diagonally dominant: no zero diagonal)."""
    n = side ** dims
    index = np.arange(n).reshape((side,) * dims)
    edges = np.concatenate([np.stack([np.take(index, range(side - 1), axis=axis).ravel(),
                                      np.take(index, range(1, side), axis=axis).ravel()], 1) for axis in range(dims)])
    return ([f"{n} {len(edges) + n}"] + [f"{b} {a} -1.0" for a, b in edges]
            + [f"{i} {i} {2.0 * dims + 1.0!r}" for i in range(n)] + ["1.0"] * n)


def test_automatic_order_takes_the_better_of_both_below_20000_rows_and_amd_from_there_on(ldltcheck):
    """Below 20,000 rows the automatic order is whichever of AMD's and METIS's fills L less. From
    20,000 rows on it is AMD's, with zero diagonals or without, though METIS's would fill less
    (a nested dissection of such a matrix costs as much as tens of its factorizations), unless
    the matrix has no zero diagonal and AMD's factorization would take more than 2e9 flops: a
    150 x 150 grid stays with AMD's order, a 28 x 28 x 28 one (22,000 rows) takes METIS's."""
    for regularized in (False, True):
        small = grid_kkt(np.random.default_rng(3), 80, 3000, regularized)
        amd, metis = entries_in_l(ldltcheck, small, "amd"), entries_in_l(ldltcheck, small, "metis")
        assert (metis < amd) != regularized                      # each wins once
        assert entries_in_l(ldltcheck, small, "auto") == min(amd, metis)
        large = grid_kkt(np.random.default_rng(3), 120, 7000, regularized)
        amd, metis = entries_in_l(ldltcheck, large, "amd"), entries_in_l(ldltcheck, large, "metis")
        assert metis < amd or regularized
        assert entries_in_l(ldltcheck, large, "auto") == amd
    for side, dims, chosen in ((150, 2, "amd"), (28, 3, "metis")):
        lines = grid_lines(side, dims)
        amd, metis = entries_in_l(ldltcheck, lines, "amd"), entries_in_l(ldltcheck, lines, "metis")
        assert metis < amd
        assert entries_in_l(ldltcheck, lines, "auto") == {"amd": amd, "metis": metis}[chosen]


def slack_kkt(m, zero_slacks):
    """A KKT system of 3m rows: m variables on a ring (positive Hessian diagonal), m inequality rows
    each on two neighbouring variables and its slack (entry -1), their diagonals zero (Ipopt's
    δ_c = 0) or -1e-8, and the slacks' diagonals Σ_s, zero (a warm start's new rows, whose bound
    multipliers are zero) or 1e-2."""
    lines = []
    for i in range(m):
        d, s = m + i, 2 * m + i
        lines += [f"{i} {i} {2.0 + 0.1 * (i % 7)!r}", f"{d} {i} 1.0", f"{d} {(i + 1) % m} -0.5", f"{s} {d} -1.0",
                  f"{d} {d} {0.0 if zero_slacks else -1e-8}", f"{s} {s} {0.0 if zero_slacks else 1e-2}"]
    return [f"{3 * m} {len(lines)}"] + lines + ["1.0"] * (3 * m)


@pytest.mark.parametrize("ordering", ["amd", "auto"])
def test_a_first_order_whose_pairing_fills_l_many_times_over_is_refused(ldltcheck, ordering):
    """From 20,000 rows on, a first order whose L holds more than 8 times the entries of AMD's order
    of the same pattern with its diagonal present is not factorized: each slack, its one
    neighbour a zero-diagonal row, finds no partner and goes last, where the slacks would form a
    dense block of 25 million entries. The matrix is reported singular before any symbolic phase
    (no order chosen); once the diagonals are regularized the same pattern is ordered afresh and
    factorizes, the solution matching scipy's."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import spsolve

    m = 7000
    refused, regularized = slack_kkt(m, zero_slacks=True), slack_kkt(m, zero_slacks=False)
    out = subprocess.run([str(ldltcheck), ordering], input="\n".join(refused + regularized) + "\n",
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    words = out.stdout.split()
    assert words[:3] == ["singular", "0", "0"]
    assert words[3] == "ok" and words[8] == "1"                 # one order: the regularized matrix's
    assert int(words[5]) < 8 * 3 * m
    triples = np.array([line.split() for line in regularized[1:1 + 6 * m]], dtype=float)
    r, c, v = triples[:, 0].astype(int), triples[:, 1].astype(int), triples[:, 2]
    lower = coo_matrix((v, (r, c)), shape=(3 * m, 3 * m)).tocsr()
    a = lower + lower.T - coo_matrix((v * (r == c), (r, c)), shape=(3 * m, 3 * m)).tocsr()
    np.testing.assert_allclose(np.array(words[9:], dtype=float), spsolve(a.tocsc(), np.ones(3 * m)),
                               rtol=1e-6, atol=1e-8)


def expander(rng, n, degree):
    """A random graph's symmetric matrix, diagonally dominant: positive definite, but filled in
    almost completely by any elimination order."""
    rows = np.repeat(np.arange(n), degree)
    cols = rng.integers(0, n, n * degree)
    keep = rows != cols
    pairs = np.unique(np.stack([np.maximum(rows[keep], cols[keep]), np.minimum(rows[keep], cols[keep])], 1), axis=0)
    lines = [f"{n} {len(pairs) + n}"] + [f"{a} {b} 1.0" for a, b in pairs]
    lines += [f"{i} {i} {2.0 * degree + 10}" for i in range(n)] + ["1.0"] * n
    return lines


def run_with_memory(exe, lines, megabytes):
    """ldltcheck (automatic order) under an address-space limit of ``megabytes``."""
    limit = megabytes << 20
    return subprocess.run([str(exe), "auto"], input="\n".join(lines) + "\n", capture_output=True, text=True,
                          timeout=300, preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (limit, limit)))


def test_a_factor_that_would_not_fit_is_reported_singular(ldltcheck):
    """An order whose L would take more than half of the memory the process may use is not
    factorized: the matrix is reported singular (Ipopt then regularizes it), and the same object
    goes on to factorize the next matrix.  Under 128 MB the count of L refuses the order before it
    is laid out (no order chosen); under 256 MB the count passes and the supernodal panels refuse
    it (one order chosen).  With memory enough, the same matrix factorizes."""
    rng = np.random.default_rng(5)
    big = expander(rng, 8000, 10)
    small = ["2 3", "0 0 2.0", "1 0 1.0", "1 1 3.0", "1.0", "2.0"]
    for megabytes, orders in [(128, "0"), (256, "1")]:
        tight = run_with_memory(ldltcheck, big + small, megabytes)
        assert tight.returncode == 0, tight.stderr
        words = tight.stdout.split()
        assert words[:2] == ["singular", "0"]
        assert words[2] == orders, (megabytes, words[:3])
        assert words[3] == "ok" and np.allclose([float(w) for w in words[-2:]], [0.2, 0.6])
    roomy = run_with_memory(ldltcheck, big, 2048)
    assert roomy.returncode == 0, roomy.stderr
    status, _, entries = roomy.stdout.split()[:3]
    assert status == "ok" and int(entries) * 8 > (256 << 20) // 4   # L alone: a quarter of the tight limit


def test_threads_other_than_one_or_two_are_refused(driver, ldltcheck, tmp_path):
    nl = tmp_path / "hs071.nl"
    nl.write_bytes((FIXTURES / "hs071.nl").read_bytes())
    r = run(driver, nl, "linear_solver=ldlt", "ldlt_threads=3")
    assert r.returncode == 1 and "ldlt_threads must be 1 or 2, got '3'" in r.stderr
    assert not nl.with_suffix(".sol").exists()
    out = subprocess.run([str(ldltcheck), "amd", "supernodal", "3"], input="1 1\n0 0 1.0\n1.0\n",
                         capture_output=True, text=True)
    assert out.returncode == 2 and "the threads are 1 or 2" in out.stderr


def test_index_out_of_range_is_refused(ldltcheck):
    out = subprocess.run([str(ldltcheck)], input="2 1\n0 2 1.0\n1 1\n", capture_output=True, text=True)
    assert out.returncode == 2 and "out of range" in out.stderr


@pytest.mark.parametrize("prob", PROBLEMS, ids=[p.name for p in PROBLEMS])
def test_classic_optimum_with_ldlt(driver, tmp_path, prob):
    st, sol = solve(driver, FIXTURES / f"{prob.name}.nl", tmp_path, "tol=1e-10", "linear_solver=ldlt")
    assert sol.solve_result_num == 0, sol.message
    assert st["objective"] == pytest.approx(prob.f_star, rel=prob.rtol, abs=1e-6)
    assert st["ldlt_factorizations"] >= st["iterations"] and st["ldlt_solves"] >= st["iterations"]
    assert 0.0 <= st["ldlt_order_s"] <= st["ldlt_factor_s"] and st["ldlt_solve_s"] > 0.0


def test_ldlt_is_announced_and_used(driver, tmp_path):
    nl = tmp_path / "hs071.nl"
    nl.write_bytes((FIXTURES / "hs071.nl").read_bytes())
    r = run(driver, nl, "-AMPL", "linear_solver=ldlt")
    assert r.returncode == 0, r.stderr
    assert "running with linear solver ldlt." in r.stdout and "ma27" not in r.stdout
    assert "EXIT: Optimal Solution Found." in r.stdout


def test_last_linear_solver_word_wins(driver, tmp_path):
    """ldlt first, mumps last (say from ipopt_options and the command line): MUMPS runs, and the
    driver neither announces ldlt nor turns MC19 scaling off for it."""
    nl = tmp_path / "hs071.nl"
    nl.write_bytes((FIXTURES / "hs071.nl").read_bytes())
    r = run(driver, nl, "-AMPL", "linear_solver=ldlt", "linear_solver=mumps")
    assert r.returncode == 0, r.stderr
    assert "linear solver ldlt" not in r.stdout and "running with linear solver mumps" in r.stdout
    assert "EXIT: Optimal Solution Found." in r.stdout
