"""
Build an independent Pinocchio model of the arm from the same YAML model.

Pinocchio knows nothing of the parallelogram: it gets the full five-joint chain (four
revolute, one prismatic) and the caller projects with G (q5 = G q, tau = G^T tau5), as the
design prescribes (a mimic-joint model is not used: pin 4.1's aba refuses it).
"""

import numpy as np
import pinocchio as pin


def _dh_constant(theta0, d0, a, alpha):
    """Return the constant part Rz(theta0) Tz(d0) Tx(a) Rx(alpha) of a DH row as an SE3."""
    rz = pin.SE3(pin.utils.rotate('z', theta0), np.zeros(3))
    tz = pin.SE3(np.eye(3), np.array([0.0, 0.0, d0]))
    tx = pin.SE3(np.eye(3), np.array([a, 0.0, 0.0]))
    rx = pin.SE3(pin.utils.rotate('x', alpha), np.zeros(3))
    return rz * tz * tx * rx


def build(model):
    """Return (pin.Model, G (5, 3)) for an ArmModel."""
    dh = model.dh
    pm = pin.Model()
    pm.gravity = pin.Motion(np.asarray(model.gravity, dtype=float), np.zeros(3))
    parent = 0
    placement = pin.SE3.Identity()
    for i in range(5):
        joint = pin.JointModelRZ() if dh['revolute'][i] else pin.JointModelPZ()
        jid = pm.addJoint(parent, joint, placement, f'dh_joint_{i + 1}')
        const = _dh_constant(dh['theta0'][i], dh['d0'][i], dh['a'][i], dh['alpha'][i])
        link = model.links[i]
        inertia = pin.Inertia(link.mass, np.asarray(link.com), np.asarray(link.inertia))
        pm.appendBodyToJoint(jid, const.act(inertia), pin.SE3.Identity())
        parent, placement = jid, const
    return pm, np.array(dh['G'])
