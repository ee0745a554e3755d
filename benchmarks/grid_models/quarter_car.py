"""Vertical quarter car on a road input (benchmark family of bench_identify_grid): body and wheel, free ks and cs."""
from lagrange_gen import Model

model = Model("grid_quarter_car")
t = model.t
ms, mu = model.parameters(ms=300.0, mu=40.0)            # body and wheel masses [kg]
ks = model.parameter("ks", 2.0e4, free=True)           # suspension spring [N/m]
cs = model.parameter("cs", 1500.0, free=True)          # suspension damper [N s/m]
kt = model.parameter("kt", 1.8e5)                      # tyre [N/m]
z_s, z_u = model.coordinates("z_s z_u")
w = model.input("w")                                   # road profile under the tyre [m]
model.kinetic_energy = (ms * z_s.diff(t)**2 + mu * z_u.diff(t)**2) / 2
model.element("susp", deflection=z_s - z_u, stiffness=ks, damping=cs)
model.element("tyre", deflection=z_u - w, stiffness=kt)
model.output("acc_body", z_s.diff(t, 2))
model.output("acc_wheel", z_u.diff(t, 2))
model.output("defl", z_s - z_u)
