"""The plant: the true arm a controller drives, a perturbed copy of its model. The ``Plant``
protocol and the Pinocchio plant (:mod:`~fxst.plants.plant`), the MuJoCo plant
(:mod:`~fxst.plants.mujoco_plant`), a plant from a second URDF (:mod:`~fxst.plants.plant_urdf`),
and its parts: inertial perturbations (:mod:`~fxst.plants.perturbation`), ``d(t)``
(:mod:`~fxst.plants.disturbance`), their block schedule (:mod:`~fxst.plants.schedule`), joint
friction (:mod:`~fxst.plants.joint_friction`), a payload (:mod:`~fxst.plants.payload`), the
actuator stages (:mod:`~fxst.plants.actuator`) and the sensors (:mod:`~fxst.plants.sensors`)."""
