"""The README's example: an initial dose under an uncertain decay rate.

Choose the smallest initial dose x0 such that, on average over the decay rate
k ~ U(0.5, 1.5), the state x(t, k) (dx/dt = -k x, x(0) = x0) has an integral over
t in [0, 1] of at least 1. Closed form: x0* = 1 / E_k[(1 - e^-k) / k].
"""

import numpy as np
from scipy.integrate import quad

import infmcm as im

m = im.InfiniteModel("stochastic-dose")
m.t = im.InfiniteParameter(im.Interval(0, 1))
m.k = im.RandomParameter(im.Uniform(0.5, 1.5))        # uncertain decay rate
m.x0 = im.Var(bounds=(0, 10), start=1.0)              # the decision: initial dose
m.x = im.InfiniteVar(m.t, m.k, start=1.0)             # one trajectory per sample of k
m.ode = im.Constraint(im.deriv(m.x, m.t) == -m.k * m.x)
m.init = im.Constraint(m.x(0, m.k) == m.x0)
m.cover = im.Constraint(im.expect(im.integral(m.x, m.t), m.k) >= 1)
m.obj = im.Objective(m.x0, sense="min")

print(m)
res = m.solve(time=im.Collocation(nfe=10, ncp=3), samples=im.Sobol(64, seed=1), progress=False)

k = res.supports(m.k)[:, 0]
w = res.weights(m.k)
in_sample = 1.0 / np.sum(w * (1 - np.exp(-k)) / k)       # exact optimum for these samples
exact = 1.0 / quad(lambda s: (1 - np.exp(-s)) / s, 0.5, 1.5)[0]   # E over U(0.5, 1.5)
print(f"\nstatus {res.status.value}, x0 = {res.value(m.x0):.8f}")
print(f"optimum on these 64 samples {in_sample:.8f}, over the distribution {exact:.8f}")
print(res.per_sample().head(3).to_string(index=False))
