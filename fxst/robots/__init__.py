"""The robot models: URDF checks and Pinocchio models (:mod:`~fxst.robots.robot`), robots by
name or path (:mod:`~fxst.robots.catalog`), joint limits in tangent coordinates
(:mod:`~fxst.robots.joint_limits`), the column-batched dynamics (:mod:`~fxst.robots.dynamics`),
``fxst check`` (:mod:`~fxst.robots.urdf_check`) and the Panda identified on a real arm
(:mod:`~fxst.robots.identified`)."""
