"""Minimum-time transfer of a double integrator, written in infmcm's modelling language.

Move a unit mass from rest at x = 0 to rest at x = d with |u| <= u_max in the least time.
Free final time: tau in [0, 1], t = tf * tau, so d/dt = (1/tf) d/dtau. The optimum is
bang-bang with T* = 2 sqrt(d / u_max).

Run: .venv/bin/python examples/demo.py   (or: make demo)
"""

import math

import infmcm as im

d, u_max = 3.0, 0.5

m = im.InfiniteModel("double-integrator")
m.tau = im.InfiniteParameter(im.Interval(0, 1))
m.tf = im.Var(bounds=(0.1, 100), start=5.0)
m.x = im.InfiniteVar(m.tau, start=lambda tau: d * tau)
m.v = im.InfiniteVar(m.tau, start=d / 5.0)
m.u = im.InfiniteVar(m.tau, bounds=(-u_max, u_max), start=0.0)
m.dx = im.Constraint(im.deriv(m.x, m.tau) == m.tf * m.v)
m.dv = im.Constraint(im.deriv(m.v, m.tau) == m.tf * m.u)
m.start_x = im.Constraint(m.x(0) == 0)
m.start_v = im.Constraint(m.v(0) == 0)
m.end_x = im.Constraint(m.x(1) == d)
m.end_v = im.Constraint(m.v(1) == 0)
m.obj = im.Objective(m.tf, sense="min")

if __name__ == "__main__":
    print(m)
    res = m.solve(time=im.Collocation(nfe=40, ncp=3), progress=False)
    exact = 2 * math.sqrt(d / u_max)
    print()
    print(res.summary()[["status", "ipopt_status", "objective", "iterations", "transcribe_s", "solve_s"]].to_string(index=False))
    print(f"\nT* = {res.value(m.tf):.6f} s   exact 2 sqrt(d/u_max) = {exact:.6f} s   "
          f"error {abs(res.value(m.tf) - exact):.1e}")
    traj = res.trajectories()
    traj["t"] = traj["tau"] * res.value(m.tf)
    print("\nTrajectory (every 20th support point):")
    print(traj[["t", "x", "v", "u"]].iloc[::20].to_string(index=False, float_format="%.4f"))
