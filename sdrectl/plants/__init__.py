"""Plant models: elastic-joint parallel robots in SDC form.

* :class:`ElasticJointPKM` -- generic elastic-joint parallel robot of the
  paper's Section 2, built from any :class:`OpenTreeModel`;
* :func:`elastic_2rrr` -- the 2-RRR manipulator of Section 4
  (:class:`Elastic2RRR`), with the paper's parameters :data:`RRR2_DEFAULTS`;
* :func:`elastic_fourbar` -- a four-bar linkage with one elastic joint
  (:class:`FourBarModel`), the worked example of the modelling guide;
* :mod:`sdrectl.plants.dae` -- an independent Lagrange-multiplier model used
  to validate the SDC plant;
* :func:`rigid_robot`, :func:`elastic_joint_robot` -- any serial robot
  from a URDF (a :class:`pinocchio.Model`), rigid or with elastic joints,
  and its inverse dynamics :func:`robot_feedforward`
  (:mod:`sdrectl.plants.robot`; Pinocchio is imported only when a robot is
  built: ``python -m pip install -e ".[robots]"``);
* :mod:`sdrectl.plants.trajectory` -- feedforward (desired state and motor
  torque) from a link-side reference, and its python-control block.
"""

from .pkm import ElasticJointPKM, OpenTreeModel
from .dae import LagrangeDAE, PlanarBody, PlanarOpenTree, PlanarPoint
from .fourbar import (FOURBAR_DEFAULTS, FOURBAR_UNITS, FourBarModel,
                      elastic_fourbar, fourbar_configuration, fourbar_dae)
from .rrr2 import (PAPER_INITIAL_QP, PAPER_PRINTED_POSE, RRR2_DEFAULTS,
                   RRR2_UNITS, Elastic2RRR, RRR2Model, default_params,
                   elastic_2rrr, initial_pose_readings, rrr2_dae,
                   scaled_params)
from .robot import (ElasticJointRobot, RigidRobot, RobotSystem,
                    elastic_joint_robot, rest_to_rest, rigid_robot,
                    robot_feedforward, scaled_robot_model)
from .trajectory import (FD_STEP, feedforward_block, link_torque,
                         link_torque_rates, pkm_feedforward)

__all__ = ["ElasticJointPKM", "OpenTreeModel", "LagrangeDAE", "PlanarBody",
           "PlanarOpenTree", "PlanarPoint", "Elastic2RRR", "RRR2Model",
           "elastic_2rrr", "rrr2_dae", "RRR2_DEFAULTS", "RRR2_UNITS",
           "default_params", "scaled_params", "PAPER_INITIAL_QP",
           "PAPER_PRINTED_POSE", "initial_pose_readings", "link_torque",
           "link_torque_rates", "pkm_feedforward", "feedforward_block",
           "FD_STEP", "FourBarModel", "elastic_fourbar",
           "fourbar_configuration", "fourbar_dae", "FOURBAR_DEFAULTS",
           "FOURBAR_UNITS", "RobotSystem", "RigidRobot", "ElasticJointRobot",
           "rigid_robot", "elastic_joint_robot", "robot_feedforward",
           "rest_to_rest", "scaled_robot_model"]
