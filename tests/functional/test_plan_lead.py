"""The residual's plan lead (TaskOptions.plan_lead): pure array math, against values computed here."""

from __future__ import annotations

import pytest
import torch

from robot_drummer.errors import UsageError
from robot_drummer.functional import mdp as F
from robot_drummer.options.task import TaskOptions

PLAN = torch.arange(6 * 2, dtype=torch.float32).view(6, 2) ** 1.5  # 6 steps of 2 joints, rows all different
START = 10  # the table's first row is song step 10


def _targets(step: int, residual: tuple[float, float], lead: float | None, max_lead: int) -> torch.Tensor:
    a = torch.tensor([[*residual, *(() if lead is None else (lead,))]])
    return F.residual_targets(PLAN, START, torch.tensor([step]), a, 0.25, max_lead)[0]


def test_without_a_lead_the_residual_corrects_the_planners_action_of_this_step():
    torch.testing.assert_close(_targets(12, (0.4, -2.0), None, 0), PLAN[2] + 0.25 * torch.tensor([0.4, -1.0]))


@pytest.mark.parametrize("k", [0, 1, 2])
def test_a_whole_lead_of_k_plays_the_planners_action_k_steps_ahead(k):
    torch.testing.assert_close(_targets(11, (0.0, 0.0), k / 2, 2), PLAN[1 + k])  # λ = 2·clip(k/2, 0, 1) = k
    torch.testing.assert_close(_targets(11, (1.0, 0.0), k / 2, 2), PLAN[1 + k] + torch.tensor([0.25, 0.0]))


def test_a_fractional_lead_interpolates_and_the_lead_is_clipped_to_0_k():
    torch.testing.assert_close(_targets(11, (0.0, 0.0), 0.25, 2), 0.5 * (PLAN[1] + PLAN[2]))  # λ = 0.5
    torch.testing.assert_close(_targets(11, (0.0, 0.0), -3.0, 2), PLAN[1])  # no lag: λ ≥ 0
    torch.testing.assert_close(_targets(11, (0.0, 0.0), 7.0, 2), PLAN[3])  # λ ≤ K
    torch.testing.assert_close(_targets(15, (0.0, 0.0), 1.0, 2), PLAN[5])  # held at the table's last row


def test_the_lead_is_one_more_action_and_only_for_a_residual():
    assert TaskOptions().action_dim == 15 and TaskOptions(guidance="residual", plan_lead=2).action_dim == 16
    for bad in (TaskOptions(plan_lead=1), TaskOptions(guidance="residual", plan_lead=-1)):
        with pytest.raises(UsageError) as err:
            bad.validate()
        assert err.value.setting == "plan_lead"
    with pytest.raises(UsageError) as err:
        TaskOptions(observe_tracking=True).validate()
    assert err.value.setting == "observe_tracking"
