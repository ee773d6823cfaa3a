"""The Dedalus 3 side of ``benchmarks/peers/dedalus_cahn_hilliard.py``.

Run by that benchmark under the Dedalus interpreter (``--dedalus-python``), never imported by
the project: ``python dedalus_side.py JSON`` with JSON = {"params": {...}, "size": N,
"T": t_end, "settings": [[timestepper, steps], ...], "points": [...], "dealias": 1.5}.
Prints one JSON line: per setting the set-up time (``build_solver`` and the initial state),
the CPU and wall time of the stepping loop alone, and u(T) at ``points``.

Equation (constant-mobility Cahn-Hilliard, Flory-Huggins bulk), Chebyshev basis on [0, 1],
first-order formulation with one tau term per order (u, u', u'', u'''), the linear part about
the mean state implicit (S = Gamma2 h''(mean)) and the remainder explicit:

    dt(u) + M G1 u'''' - M S u'' + lift(tau4) = M (G2 h'(u) - S u)''
    u'(0) = u'(1) = 0,  u'''(0) = u'''(1) = 0   (with u' = 0 at a wall, mu' = -G1 u''')
"""

import json
import logging
import sys
import time

import dedalus.public as d3
import numpy as np

logging.getLogger().setLevel(logging.WARNING)


def main() -> None:
    cfg = json.loads(sys.argv[1])
    p = cfg["params"]
    Mob, G1, G2, Nn, chi, mean = (p[k] for k in ("M", "Gamma1", "Gamma2", "N", "chi", "mean"))
    amps = p["amplitudes"]
    S = G2 * (1.0 / (Nn * mean) + 1.0 / (1.0 - mean) - 2.0 * chi)
    T = cfg["T"]
    t_setup = time.perf_counter()
    coords = d3.Coordinate("y")
    dist = d3.Distributor(coords, dtype=np.float64)
    basis = d3.Chebyshev(coords, size=cfg["size"], bounds=(0, 1), dealias=cfg["dealias"])
    u = dist.Field(name="u", bases=basis)
    t1, t2, t3, t4 = (dist.Field(name=f"t{i}") for i in range(1, 5))
    lift_basis = basis.derivative_basis(1)

    def lift(A):
        return d3.Lift(A, lift_basis, -1)

    def dy(A):
        return d3.Differentiate(A, coords)

    def hp(v):
        return (np.log(v) + 1) / Nn - np.log(1 - v) - 1 + chi * (1 - 2 * v)

    u1 = dy(u) + lift(t1)
    u2 = dy(u1) + lift(t2)
    u3 = dy(u2) + lift(t3)
    ns = {"u": u, "t1": t1, "t2": t2, "t3": t3, "t4": t4, "u1": u1, "u2": u2, "u3": u3,
          "dy": dy, "lift": lift, "hp": hp, "Mob": Mob, "G1": G1, "G2": G2, "S": S}
    prob = d3.IVP([u, t1, t2, t3, t4], namespace=ns)
    prob.add_equation("dt(u) + Mob*G1*dy(u3) - Mob*S*u2 + lift(t4) "
                      "= Mob*dy(dy(G2*hp(u) - S*u))")
    prob.add_equation("u1(y=0) = 0")
    prob.add_equation("u1(y=1) = 0")
    prob.add_equation("u3(y=0) = 0")
    prob.add_equation("u3(y=1) = 0")
    t_problem = time.perf_counter() - t_setup
    y = dist.local_grid(basis, scale=1)
    out = []
    for name, n in cfg["settings"]:
        t0 = time.perf_counter()
        solver = prob.build_solver(getattr(d3, name))
        solver.sim_time = 0.0
        u.change_scales(1)
        u["g"] = mean + sum(A * np.cos((k + 1) * np.pi * y) for k, A in enumerate(amps))
        for tau in (t1, t2, t3, t4):
            tau["g"] = 0.0
        setup = time.perf_counter() - t0
        dt = T / n
        c0, w0 = time.process_time(), time.perf_counter()
        for _ in range(n):
            solver.step(dt)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        vals = [float(np.ravel(u(y=float(yi)).evaluate()["g"])[0]) for yi in cfg["points"]]
        out.append({"scheme": name, "steps": n, "setup_s": setup, "cpu_s": cpu,
                    "wall_s": wall, "t_end": float(solver.sim_time), "u": vals})
    print(json.dumps({"problem_s": t_problem, "runs": out}))


if __name__ == "__main__":
    main()
