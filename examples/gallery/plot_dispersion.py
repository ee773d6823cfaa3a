"""
A dispersion curve
==================

The growth rate of the biomass (``phase``) mode of the uniform state against the wavenumber,
model 2 at the figure-1 parameters, from the closed form of the linearised system
(``biofilm dispersion``). Inside the spinodal (``phi0 = 0.05``) a band of long waves grows;
outside it (``phi0 = 0.2``, Table 1's value) every mode decays. The walls admit
``k = n pi`` only (the dots).
"""

import matplotlib.pyplot as plt
import numpy as np

import biofilm_kinetics as bk

k = np.linspace(0.0, 60.0, 400)
walls = np.pi * np.arange(1, 20)
fig, ax = plt.subplots()
for phi0 in (0.05, 0.2):
    sigma = bk.dispersion(2, "uniform", k, preset="fig1", phi0=phi0)["phase"]
    line, = ax.plot(k, np.real(sigma), label=f"phi0 = {phi0}")
    at_walls = bk.dispersion(2, "uniform", walls, preset="fig1", phi0=phi0)["phase"]
    ax.plot(walls, np.real(at_walls), "o", color=line.get_color(), ms=3)
ax.axhline(0.0, color="0.5", lw=0.8)
ax.set_xlabel("wavenumber k")
ax.set_ylabel("Re sigma (phase branch)")
ax.set_title("model 2, fig1 parameters, uniform state")
ax.legend()
plt.show()
