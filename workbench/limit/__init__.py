"""The limit of performance: the best any controller could do on a window of the record.

With the whole window known in advance, the element's input on the controller's sample
grid that minimises the ISO-weighted seat acceleration's mean square subject to the
travel limit ε and the input's range is a convex QP for a linear element (the ideal
actuator) and, for the muscle pair and the MR damper, for the convex relaxation over
their force box; its optimum bounds every causal controller on the same window
(docs/science.md §12). Solved by cvxpy (Clarabel) and by Ipopt through CasADi with two
transcriptions (collocation, multiple shooting). The estimate
(:class:`~workbench.limit.estimate.ElementEstimate`, kind ``estimate``) poses the same
problem on the element's own non-linear model, solved locally from several starts.
"""

from workbench.limit.estimate import ElementEstimate
from workbench.limit.front import LimitFront, epsilon_range, trace_limit_front
from workbench.limit.model import LinearModel, element_model, force_model, is_linear_element
from workbench.limit.problem import LimitProblem, LinearLimit, Trajectory
from workbench.limit.qp import least_travel, solve_qp
from workbench.limit.result import KINDS, STATUSES, LimitPoint
from workbench.limit.study import StudyLimit
from workbench.limit.transcription import TRANSCRIPTIONS, Collocation, MultipleShooting
from workbench.limit.window import RecordWindow

__all__ = [
    "ElementEstimate",
    "LimitFront",
    "epsilon_range",
    "trace_limit_front",
    "LinearModel",
    "element_model",
    "force_model",
    "is_linear_element",
    "LimitProblem",
    "LinearLimit",
    "Trajectory",
    "least_travel",
    "solve_qp",
    "KINDS",
    "STATUSES",
    "LimitPoint",
    "StudyLimit",
    "TRANSCRIPTIONS",
    "Collocation",
    "MultipleShooting",
    "RecordWindow",
]
