"""Lateral wheelset on a bogie frame (benchmark family of bench_identify_grid): linear creep, track alignment input.

Coordinates: wheelset lateral displacement ``y_w`` and yaw ``psi_w``, bogie frame lateral ``y_b``;
the car body is fixed (the secondary lateral suspension acts to ground). Linear Kalker creep at
the constant speed ``V``: lateral creep force ``-2 f22 (y_w'/V - psi_w)`` along ``y_w``, longitudinal
creep moment ``-2 f11 b0 (b0 psi_w'/V + lam (y_w - y_a)/r0)`` along ``psi_w`` (``y_a`` the track's
lateral alignment, the input; conicity ``lam``, rolling radius ``r0``, half gauge ``b0``).
Free: the primary lateral and yaw stiffnesses and the secondary lateral damping.  ``y_a`` enters only
inside a load's force, so the model declares it delayable (``model.input_delays``: an ``input_delay`` candidate).
"""
from lagrange_gen import Model

model = Model("grid_wheelset_lateral")
t = model.t
mw, Iw, mb = model.parameters(mw=1500.0, Iw=700.0, mb=2500.0)       # [kg], [kg m^2], [kg]
V, f11, f22 = model.parameters(V=25.0, f11=8.0e6, f22=7.0e6)       # [m/s], creep coefficients [N]
lam, r0, b0 = model.parameters(lam=0.15, r0=0.46, b0=0.75)
kpy = model.parameter("kpy", 4.0e6, free=True)                     # primary lateral [N/m]
cpy = model.parameter("cpy", 2.0e4)                                # primary lateral damping [N s/m]
kpsi = model.parameter("kpsi", 2.0e6, free=True)                   # primary yaw [N m/rad]
ksy = model.parameter("ksy", 4.0e5)                                # secondary lateral [N/m]
csy = model.parameter("csy", 3.0e4, free=True)                     # secondary lateral damper [N s/m]
y_w, psi_w, y_b = model.coordinates("y_w psi_w y_b")
y_a = model.input("y_a")                                           # track lateral alignment [m]
model.input_delays = {"y_a": 0.0}                                  # a displacement in the creep law: measured apart from the wheel's passage, it may act late
d = lambda q: q.diff(t)
model.kinetic_energy = (mw * d(y_w)**2 + Iw * d(psi_w)**2 + mb * d(y_b)**2) / 2
model.element("prim_lat", deflection=y_w - y_b, stiffness=kpy, damping=cpy)
model.element("prim_yaw", deflection=psi_w, stiffness=kpsi, damping=0.05 * kpsi / 50.0)
model.element("sec_lat", deflection=y_b, stiffness=ksy, damping=csy)
model.load("creep_lat", along=y_w, force=-2 * f22 * (d(y_w) / V - psi_w))
model.load("creep_long", along=psi_w, force=-2 * f11 * b0 * (b0 * d(psi_w) / V + lam * (y_w - y_a) / r0))
model.output("acc_wheelset", y_w.diff(t, 2))
model.output("yaw_rate", d(psi_w))
model.output("acc_frame", y_b.diff(t, 2))
