"""
pd_controller_node: decentralized PD on the worst-case inertia (seed §3, eq. 20).

tau = -K_d qd - K_p (q - q_d), K_p = B_max w_n^2, K_d = 2 B_max zeta w_n.  B_max is
computed at start-up with davinci_dynamics.dynamics.worst_case_inertia (and logged with
its maximizing configurations) unless the parameter b_max overrides it.
"""

from davinci_dynamics.ros_node_runner import main_for

from .controllers import PdController
from .ros_controller_base import ControllerNodeBase


class PdControllerNode(ControllerNodeBase):
    """The decentralized PD controller as a node (topics in ros_controller_base)."""

    NODE_NAME = 'pd_controller_node'
    EXTRA_PARAMETERS = {
        'b_max': (None, 'worst-case inertia diag(B_max) (list of 3: kg m^2, kg m^2, kg); '
                  'unset or empty: computed with worst_case_inertia at start-up', True),
        'q3_nominal_m': (None, 'insertion (m) at which B_max is evaluated; unset: the '
                         "model's q3_nominal where insertion is unbounded", True),
    }
    CONTROLLER = PdController


main = main_for(PdControllerNode)

if __name__ == '__main__':
    main()
