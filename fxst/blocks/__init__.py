"""The paper's building blocks, shared by its controllers (:mod:`fxst.controllers`): the
sliding surface (13) and Ψ (:mod:`~fxst.blocks.sliding`), the super-twisting terms f1, f2 of
Lemma 1 (:mod:`~fxst.blocks.super_twisting`) and the I&I disturbance observer (15)–(21)
(:mod:`~fxst.blocks.observer`)."""
