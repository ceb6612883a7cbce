"""
computed_torque_node: centralized computed-torque control (seed §4, eq. 42).

tau = n^(q, qd) + B^(q) (qdd_d - K_d (qd - qd_d) - K_p (q - q_d)), K_p = w_n^2,
K_d = 2 zeta w_n, with B^ and n^ from the model scaled by mass_scale (the estimate).
"""

from davinci_dynamics.ros_node_runner import main_for

from .controllers import ComputedTorqueController
from .ros_controller_base import ControllerNodeBase


class ComputedTorqueNode(ControllerNodeBase):
    """The computed-torque controller as a node (topics in ros_controller_base)."""

    NODE_NAME = 'computed_torque_node'
    EXTRA_PARAMETERS = {
        'mass_scale': (1.0, 'estimate = model with every mass and inertia times this '
                       '(1.0: exact model)', False),
    }
    CONTROLLER = ComputedTorqueController


main = main_for(ComputedTorqueNode)

if __name__ == '__main__':
    main()
