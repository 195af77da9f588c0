"""The paper's formulas (1)-(4) come out of the phrases it gives them for."""

from services.grounder.core import ground


def _section(reply, section):
    return [c.formula for c in reply.spec.conjuncts if c.section == section]


def test_formulas_1_and_2_sorting_pickup_right_hand(model, scenes):
    reply = ground("Pick up the blue cube with your right hand", scenes("sorting-02"), model)
    assert [(s.action, s.gripper, s.object) for s in reply.scopes] == [
        ("pickup", "right", "cube_blue_1")]
    assert "(!observed_cube_blue' | right_gripper) -> !pickup_right'" in _section(reply, "sys_trans")
    assert _section(reply, "sys_liveness") == ["pickup_right"]
    assert "[SYS_LIVENESS]\n" in reply.spec_text and "pickup_right" in reply.spec_text


def test_formulas_3_and_4_stacking_take(model, scenes):
    reply = ground("Take the red cube", scenes("stacking-01"), model)
    assert [(s.action, s.gripper, s.object) for s in reply.scopes] == [
        ("pickup", "right", "cube_red_1")]
    assert ("(!observed_cube_red' | understack_cube_red' | right_gripper) -> !pickup_right'"
            in _section(reply, "sys_trans"))
    assert _section(reply, "sys_liveness") == ["pickup_right"]


def test_every_conjunct_is_tagged_and_roles_are_marked(model, scenes):
    reply = ground("Pick up the blue cube and drop it in the right bin.", scenes("sorting-02"),
                   model)
    assert all(c.source for c in reply.spec.conjuncts)
    roles = {v.name: v.role for v in reply.spec.inputs + reply.spec.outputs}
    assert roles["observed_cube_blue"] == "sensor"
    assert roles["pickup_right"] == "action" and roles["drop_right"] == "action"
    assert roles["right_gripper"] == "memory"
    assert ("right_gripper' <-> ((pickup_right' | right_gripper) & !(drop_right'))"
            in _section(reply, "sys_trans"))
    assert "(!right_bin_clear' | !right_gripper) -> !drop_right'" in _section(reply, "sys_trans")


def test_several_objects_get_object_specific_actions(model, scenes):
    reply = ground("Put the blue cube in the right bin and put the red cube in the left bin.",
                   scenes("sorting-02"), model)
    names = {v.name for v in reply.spec.outputs if v.role == "action"}
    assert names == {"pickup_right_cube_blue", "drop_right_cube_blue", "pickup_left_cube_red",
                     "drop_left_cube_red"}


def test_reply_decodes_as_the_bus_contract(model, scenes):
    import msgspec

    from common.messages import GroundReply
    reply = ground("Pick up the blue cube with your right hand and drop it in the right bin",
                   scenes("sorting-02"), model)
    again = msgspec.json.decode(msgspec.json.encode(reply), type=GroundReply)
    assert again.scopes == reply.scopes and again.spec == reply.spec
