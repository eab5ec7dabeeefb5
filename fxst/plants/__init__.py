"""The plant: the true arm a controller drives, a perturbed copy of its model. The ``Plant``
protocol and the Pinocchio plant (:mod:`~fxst.plants.plant`), the MuJoCo plant
(:mod:`~fxst.plants.mujoco_plant`), a plant from a second URDF (:mod:`~fxst.plants.plant_urdf`),
and its parts: inertial perturbations (:mod:`~fxst.plants.perturbation`), ``d(t)``
(:mod:`~fxst.plants.disturbance`), joint friction (:mod:`~fxst.plants.joint_friction`), a
payload (:mod:`~fxst.plants.payload`), the actuator stages (:mod:`~fxst.plants.actuator`), the
sensors (:mod:`~fxst.plants.sensors`); RK4 under a zero-order hold
(:mod:`~fxst.plants.integrator`) and the Panda identified on a real arm
(:mod:`~fxst.plants.identified`)."""
