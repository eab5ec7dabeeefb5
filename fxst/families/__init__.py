"""Task families: the tasks a manipulator controller is used for (``docs/families.md``).

``registry`` (the families, their tasks, the reference kinds), one module per family
(``point_to_point``, ``cartesian_path``, ``pick``, ``push``, ``speed``; ``tracking`` is
:mod:`fxst.reference`), ``ee_figures`` (the end-effector figures of a recorded run, pure
functions) and ``figures`` (which figures a family's run gets: the bench's columns).
"""
