"""Two-mass drive (benchmark family of bench_identify_grid): motor and load inertias on an elastic shaft, motor torque input.

``J_m theta_m'' = u - T_shaft - b_m theta_m'`` and ``J_l theta_l'' = T_shaft - b_l theta_l'`` with
``T_shaft = k (theta_m - theta_l) + c (theta_m' - theta_l')``; ``u`` is the commanded motor torque [N m]: the
drive's current loop applies it, so it may act late (``model.input_delays``: an ``input_delay`` candidate).
Measured: both speeds (encoders) and the shaft torque (a torque sensor). Free: k, c, b_l.
"""
from lagrange_gen import Model

model = Model("grid_two_mass_drive")
t = model.t
Jm, Jl = model.parameters(Jm=0.05, Jl=0.15)                  # [kg m^2]
k = model.parameter("k", 200.0, free=True)                   # shaft torsional stiffness [N m/rad]
c = model.parameter("c", 0.4, free=True)                     # shaft damping [N m s/rad]
bl = model.parameter("bl", 0.5, free=True)                   # load bearing viscous friction [N m s/rad]
bm = model.parameter("bm", 0.1)                              # motor bearing viscous friction [N m s/rad]
th_m, th_l = model.coordinates("theta_m theta_l")
u = model.input("u")
model.input_delays = {"u": 0.0}                              # a commanded torque: the drive's current loop may apply it late
model.kinetic_energy = (Jm * th_m.diff(t)**2 + Jl * th_l.diff(t)**2) / 2
model.element("shaft", deflection=th_m - th_l, stiffness=k, damping=c)
model.element("bearing_l", deflection=th_l, damping=bl)
model.element("bearing_m", deflection=th_m, damping=bm)
model.load("motor", along=th_m, force=u)
model.output("speed_motor", th_m.diff(t))
model.output("speed_load", th_l.diff(t))
model.output("torque_shaft", model.force_of("shaft"))
