"""The free path (``nlp.path = "free"``): the task motion itself is optimised.

One pipeline, :func:`crossing.free_path.pipeline.plan_free`, read top to bottom; the
``nlp`` method (:mod:`crossing.methods.nlp`) is a thin adapter over it that hands it the
fixed-path planner (the warm start and the give-way reference). Its modules, in the
order the pipeline uses them (each imports only modules above it in this list, or
those of :mod:`crossing.nlp` and the core):

* :mod:`~crossing.free_path.statement`: :class:`FreePathSetup`, the numbers one solve
  needs;
* the transcription, the NLP of steps 2-3: :mod:`~crossing.free_path.derivatives` (SX
  derivatives of the node rows placed in the NLP's Jacobian and Hessian),
  :mod:`~crossing.free_path.nodes` (the closed-loop model at one node, from the
  symbolic twin), :mod:`~crossing.free_path.draft` (the unknowns, their bounds, guess
  and scales), :mod:`~crossing.free_path.rows` (constraint rows and objective),
  :mod:`~crossing.free_path.solver` (IPOPT on the finished draft, its cache) and
  :mod:`~crossing.free_path.transcription` (the steps in order);
* :mod:`~crossing.free_path.warm`: step 1, the warm start (a fixed-path optimum along
  the line or a via path) and the joint states along it;
* :mod:`~crossing.free_path.grid_checks` and :mod:`~crossing.free_path.solve`: steps
  2-3, solve in the deviation homotopy's boxes, then refine (tighten the bounds, double
  the intervals) on what the core's samples show between the nodes;
* :mod:`~crossing.free_path.verify`: steps 4-5, the Solution from the core's samples,
  and the give-way rule (the line's optimum when it scores better);
* :mod:`~crossing.free_path.pipeline`: the five steps.

Importing this package does not import CasADi; its modules do. Full description:
docs/free_path.md.
"""
