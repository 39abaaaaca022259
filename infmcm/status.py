"""Solve statuses: IPOPT's return status, mapped to what a user acts on."""

from __future__ import annotations

import enum


class SolveStatus(enum.Enum):
    """Outcome of a solve. Only :attr:`OPTIMAL` (and, if accepted, :attr:`ACCEPTABLE`)
    mean that the returned point solves the transcribed problem."""

    OPTIMAL = "optimal"
    """IPOPT's Solve_Succeeded: a local optimum to the requested tolerances."""

    ACCEPTABLE = "acceptable"
    """Solved_To_Acceptable_Level: converged to the looser 'acceptable' tolerances only."""

    INFEASIBLE = "infeasible"
    """Infeasible_Problem_Detected: IPOPT converged to a point of local infeasibility."""

    ITERATION_LIMIT = "iteration_limit"
    """Maximum_Iterations_Exceeded: raise max_iter or improve the start."""

    TIME_LIMIT = "time_limit"
    """The time limit was reached (infmcm's own limit, or IPOPT's CPU/wall time limits)."""

    RESTORATION_FAILED = "restoration_failed"
    """Restoration_Failed: IPOPT could not regain feasibility from its current point."""

    DIVERGING = "diverging"
    """Diverging_Iterates: variables grow without bound; add bounds."""

    SMALL_STEP = "small_step"
    """Search_Direction_Becomes_Too_Small: no further progress possible."""

    EVALUATION_ERROR = "evaluation_error"
    """Invalid_Number_Detected, or a function evaluation failed (log of a negative, ...)."""

    USER_STOP = "user_stop"
    """User_Requested_Stop: a callback asked IPOPT to stop."""

    ERROR = "error"
    """Any other IPOPT failure (invalid problem or option, too few degrees of freedom,
    memory, internal error, exception)."""

    @property
    def success(self) -> bool:
        return self is SolveStatus.OPTIMAL


#: IPOPT's ApplicationReturnStatus codes (as cyipopt reports them) -> (name, status).
IPOPT_STATUS = {
    0: ("Solve_Succeeded", SolveStatus.OPTIMAL),
    1: ("Solved_To_Acceptable_Level", SolveStatus.ACCEPTABLE),
    2: ("Infeasible_Problem_Detected", SolveStatus.INFEASIBLE),
    3: ("Search_Direction_Becomes_Too_Small", SolveStatus.SMALL_STEP),
    4: ("Diverging_Iterates", SolveStatus.DIVERGING),
    5: ("User_Requested_Stop", SolveStatus.USER_STOP),
    6: ("Feasible_Point_Found", SolveStatus.OPTIMAL),
    -1: ("Maximum_Iterations_Exceeded", SolveStatus.ITERATION_LIMIT),
    -2: ("Restoration_Failed", SolveStatus.RESTORATION_FAILED),
    -3: ("Error_In_Step_Computation", SolveStatus.ERROR),
    -4: ("Maximum_CpuTime_Exceeded", SolveStatus.TIME_LIMIT),
    -5: ("Maximum_WallTime_Exceeded", SolveStatus.TIME_LIMIT),
    -10: ("Not_Enough_Degrees_Of_Freedom", SolveStatus.ERROR),
    -11: ("Invalid_Problem_Definition", SolveStatus.ERROR),
    -12: ("Invalid_Option", SolveStatus.ERROR),
    -13: ("Invalid_Number_Detected", SolveStatus.EVALUATION_ERROR),
    -100: ("Unrecoverable_Exception", SolveStatus.ERROR),
    -101: ("NonIpopt_Exception_Thrown", SolveStatus.ERROR),
    -102: ("Insufficient_Memory", SolveStatus.ERROR),
    -199: ("Internal_Error", SolveStatus.ERROR),
}
