"""The door-room model of tutorial 00: plans reach both doors; the three handlers agree."""

import torch

import ppl_ige as ige
from ppl_ige.goals import goal_model, synthetic_observations
from ppl_ige.inference import enumerate_posterior
from ppl_ige.inference.importance import importance
from ppl_ige.inference.smc import smc
from ppl_ige.models.door_room import DoorRoom, build_room, door_task


def test_door_inferred_alike_by_all_three_handlers():
    scene = DoorRoom(build_room())
    plans = ige.plan(scene.body, door_task([0, 1]))
    assert (plans.final_error < 0.01).all()
    y = synthetic_observations(scene, 0, seed=2)
    with ige.handlers.cache():
        exact = enumerate_posterior(goal_model, scene, y, max_plate_nesting=0)
        posts = [importance(goal_model, scene, y, num_samples=20_000, seed=0, max_plate_nesting=0),
                 smc(goal_model, scene, y, num_particles=20_000, seed=0, rejuvenate=True,
                     max_plate_nesting=0)]
    assert float(exact.probs("door")[0]) > 0.99
    assert abs(float(exact.step_probs("door")[0, 0]) - 0.5) < 0.05, "the start says little about the door"
    for post in posts:
        d = 0.5 * (post.step_probs("door").double() - exact.step_probs("door").double()).abs().sum(-1)
        assert d.max() <= 0.03
        assert abs(post.log_evidence - exact.log_evidence) <= 3 * post.log_evidence_se
    torch.testing.assert_close(posts[0].support("door"), exact.support("door"))
