"""Experiment: does a per-(obstacle, step) perspective hull that carries cost lift the root bound?

Issue 7 proposes a disjunctive-hull / perspective form of each (obstacle, step)
separation disjunction, each side with its own copy of the robot position
and of the obstacle position, and the cost lower bound

    F = alpha_r (|p_k - p_1|^2 / (k-1) + alpha_re / (1 + alpha_re (T-k)) |g - p_k|^2)
        + alpha_o |o_k - o_1|^2 / ((k-1) tau)

(the cheapest path through p_k, and the cheapest motion of the obstacle to
o_k, both by Cauchy-Schwarz) in perspective form ``v_j lambda_j >= F(q_j,
e_j) lambda_j^2`` with ``J >= sum_j v_j``.  This script builds it directly in
pyscipopt on two one-obstacle scenes (T = 12) and prints SCIP's root bound
(node limit 1) next to the paper's big-M form.

Measured here (pyscipopt 6.3 / SCIP 10, 2026-12-12):

    go-around  bigm  root bound 1.1261  opt 1.2664  nodes   29  1.2 s
    go-around  hull  root bound 1.1261  opt 1.2664  nodes  389  19.3 s
    push       bigm  root bound 1.1261  opt 5.5675  nodes   21  1.3 s
    push       hull  root bound 1.1261  opt 5.5675  nodes   50  27.3 s

The root bound does not move.  The hull is exact for a problem with ONE
(obstacle, step) pair, but the real problem has one pair per step and the
relaxation mixes a different side at every step: at each step the robot is
half "just behind" and half "just ahead" of the obstacle (or a quarter on
each side), which costs almost nothing in F because the path cost is
translation invariant and only weakly anchored to the start and the goal.
What is violated is continuity between steps, which no per-step hull sees.
A relaxation that pays for pushing must link the steps (e.g. a disjunction
per obstacle over the whole crossing, or segment-consistent sides).

Run: python benchmarks/experiments/hull_root_bound.py  (about a minute)
"""
import tempfile
import time
from pathlib import Path

import numpy as np
import pyscipopt
from pyscipopt import quicksum

IPOPT_FOLDER = tempfile.TemporaryDirectory(prefix="modcore-ipopt-")  # private to this run, removed at exit
IPOPT_OPTIONS = str(Path(IPOPT_FOLDER.name) / "ipopt.opt")
Path(IPOPT_OPTIONS).write_text("mumps_pivot_order 0\n")

def build(scene, hull=True, bigm=True):
    """The one-obstacle MOD problem in pyscipopt: the paper's big-M rows, plus the hull when asked."""
    T, tau = scene["T"], scene["tau"]; ar, ao, are = 0.5, 100.0, 10.0
    s0 = np.array(scene["start"]); g = np.array(scene["goal"]); umax = scene["umax"]
    obs = scene["obs"]; rr = scene["rr"]
    bx, by = scene["bounds"]
    m = pyscipopt.Model(); m.hideOutput()
    m.setParam("nlpi/ipopt/optfile", IPOPT_OPTIONS)
    p = [[m.addVar(lb=bx[0], ub=bx[1]), m.addVar(lb=by[0], ub=by[1])] for _ in range(T)]
    for a in range(2):
        m.chgVarLb(p[0][a], s0[a])
        m.chgVarUb(p[0][a], s0[a])
    terms = []
    for k in range(T-1):
        for a in range(2):
            u = m.addVar(lb=-umax, ub=umax)
            m.addCons(p[k+1][a] == p[k][a] + tau*u)
            t = m.addVar(lb=0); m.addCons(t >= ar*(p[k+1][a]-p[k][a])*(p[k+1][a]-p[k][a])); terms.append(t)
    for a in range(2):
        t = m.addVar(lb=0); m.addCons(t >= ar*are*(p[T-1][a]-g[a])*(p[T-1][a]-g[a])); terms.append(t)
    O = []
    for (ox, oy, r, smax) in obs:
        R = rr + r
        o = [[m.addVar(lb=ox-(T-1)*tau*smax, ub=ox+(T-1)*tau*smax), m.addVar(lb=oy-(T-1)*tau*smax, ub=oy+(T-1)*tau*smax)] for _ in range(T)]
        for a, c in enumerate((ox, oy)): m.chgVarLb(o[0][a], c); m.chgVarUb(o[0][a], c)
        for k in range(T-1):
            for a in range(2):
                sv = m.addVar(lb=-smax, ub=smax)
                m.addCons(o[k+1][a] == o[k][a] + tau*sv)
                t = m.addVar(lb=0); m.addCons(t >= ao*tau*sv*sv); terms.append(t)
        O.append((o, R, (ox, oy)))
    J = quicksum(terms)
    m.setObjective(J)
    for (o, R, o1) in O:
        for k in range(1, T):
            if bigm:
                M = 60
                xi = [m.addVar(vtype="B") for _ in range(4)]
                m.addCons(p[k][0]-o[k][0] >= R - M*xi[0]); m.addCons(o[k][0]-p[k][0] >= R - M*xi[1])
                m.addCons(p[k][1]-o[k][1] >= R - M*xi[2]); m.addCons(o[k][1]-p[k][1] >= R - M*xi[3])
                m.addCons(quicksum(xi) <= 3)
            if hull:
                a_k = 1.0/k; b_k = are/(1+are*(T-1-k)); c_k = 1.0/(k*tau)
                lam = [m.addVar(vtype="B") for _ in range(4)]
                m.addCons(quicksum(lam) == 1)
                vs = []
                for j, (axis, sign) in enumerate(((0,1),(0,-1),(1,1),(1,-1))):
                    q = [m.addVar(lb=None, ub=None) for _ in range(2)]
                    e = [m.addVar(lb=None, ub=None) for _ in range(2)]
                    for a, (lo, hi) in enumerate((bx, by)):
                        m.addCons(q[a] >= lo*lam[j]); m.addCons(q[a] <= hi*lam[j])
                        ol, oh = o[k][a].getLbOriginal(), o[k][a].getUbOriginal()
                        m.addCons(e[a] >= ol*lam[j]); m.addCons(e[a] <= oh*lam[j])
                    m.addCons(sign*(q[axis]-e[axis]) >= R*lam[j])
                    v = m.addVar(lb=0)
                    # v * lam >= ar*(a_k|q - lam s0|^2 + b_k|lam g - q|^2) + ao*c_k|e - lam o1|^2
                    expr = 0
                    for a in range(2):
                        expr += ar*a_k*(q[a]-lam[j]*s0[a])**2 + ar*b_k*(q[a]-lam[j]*g[a])**2 + ao*c_k*(e[a]-lam[j]*o1[a])**2
                    m.addCons(expr <= v*lam[j])
                    vs.append((q, e, v))
                for a in range(2):
                    m.addCons(p[k][a] == quicksum(x[0][a] for x in vs))
                    m.addCons(o[k][a] == quicksum(x[1][a] for x in vs))
                m.addCons(J >= quicksum(x[2] for x in vs))
    return m

if __name__ != "__main__":
    raise SystemExit("run as a script")

one = dict(T=12, tau=0.5, start=(0,0), goal=(5,0), umax=2.0, rr=0.3, bounds=((-1,6),(-2,2)), obs=[(2.5,0,0.5,1.0)])
push = dict(T=12, tau=0.5, start=(0,0), goal=(5,0), umax=2.0, rr=0.3, bounds=((-1,6),(-0.4,0.4)), obs=[(2.5,0,0.5,1.0)])
for name, sc in (("go-around", one), ("push", push)):
    for hull in (False, True):
        m = build(sc, hull=hull)
        m.setParam("limits/nodes", 1)
        m.optimize(); root = m.getDualbound()
        m2 = build(sc, hull=hull); t=time.time(); m2.setParam("limits/time", 120); m2.optimize()
        print(name, "hull" if hull else "bigm", "root bound", round(root,4), "opt", round(m2.getObjVal(),4), m2.getStatus(), "nodes", m2.getNNodes(), "time", round(time.time()-t,2))
