"""The robot models: URDF checks and Pinocchio models (:mod:`~fxst.robots.robot`), robots by
name or path (:mod:`~fxst.robots.catalog`), joint limits in tangent coordinates
(:mod:`~fxst.robots.joint_limits`), the column-batched dynamics (:mod:`~fxst.robots.dynamics`)
and ``fxst check`` (:mod:`~fxst.robots.urdf_check`)."""
