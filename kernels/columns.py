"""Names for the components of packed rows (no Taichi): ``COLS.name`` is a component's index.

A kernel's ``row[MOTION.omega]`` reads a Python int attribute while it compiles, so it is the same
constant index as a literal, with a name the reader can follow.
"""
from __future__ import annotations


class Columns:
    def __init__(self, *names: str):
        self.names = names
        for index, name in enumerate(names):
            setattr(self, name, index)

    def __len__(self) -> int:
        return len(self.names)


# a body's prescribed motion (Scene.body_motion, the motion field): rotation centre, spin with its ramp,
# constant velocity, and an oscillation of amplitude (ampx, ampy) at frequency (Hz) with a phase (rad)
MOTION = Columns("cx", "cy", "omega", "ramp_time", "vx", "vy", "ampx", "ampy", "frequency", "phase")
# one owned pair contact's result in its slot (c_out): the force on the owner a (b gets the opposite), the
# torques on a and b, and with peaks |F_n| and the impact energy of a contact that began this step
CONTACT_OUT = Columns("fx", "fy", "torque_a", "torque_b", "fn", "energy")
# a pebble's load sum (p_acc, w_out): force, torque, and with peaks the largest |F_n| and impact energy
LOAD = Columns("fx", "fy", "torque", "fn", "energy")
# one particle's row of the state read-back (Engine.state): position, velocity, angle, spin, the alive and
# released flags (1.0/0.0) and the peak contact force and impact energy so far
STATE = Columns("x", "y", "vx", "vy", "theta", "omega", "alive", "released", "peak_force", "peak_energy")
