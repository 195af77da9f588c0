"""A recorded run's video frames: the viewer's picture, the overhead inset, the captions."""

from __future__ import annotations

import numpy as np

from common.messages import ActionBinding, CaptionLine, ExecuteRequest, RobotStatus
from common.scenes import load_scene
from services.robot import video
from services.robot.tests.test_executor import BINDINGS, one_cube_sort
from services.robot.video import ActionCaption, Captions, compose_frame
from services.robot.viewer import HEIGHT, WIDTH

SCENE = load_scene("sorting-01")
DIALOG = [CaptionLine(speaker="user", text="put the blue cube in the right bin"),
          CaptionLine(speaker="robot", text="Will the right bin be open?"),
          CaptionLine(speaker="user", text="yes")]


def _status(actions, state="running", message=""):
    return RobotStatus(run_id="r", state=state, sim_time=1.0, actions_on=actions,
                       message=message)


def _band(frame):
    return frame[HEIGHT:].astype(int)


def _action_row(frame):
    """The caption band's action line, left of the clock."""
    return frame[video.VIDEO_HEIGHT - 40:, :600].astype(int)


def test_a_frame_is_the_view_with_the_overhead_inset_and_a_caption_band():
    view = np.full((HEIGHT, WIDTH, 3), 100, np.uint8)
    overhead = np.zeros((480, 640, 3), np.uint8)
    overhead[:, :, 2] = 200                       # all blue: easy to find
    frame = compose_frame(view, overhead, Captions(dialog=DIALOG, action="watching the table"))
    assert frame.shape == (video.VIDEO_HEIGHT, video.VIDEO_WIDTH, 3)
    x0 = video.INSET_X
    inset = frame[video.INSET_MARGIN:video.INSET_MARGIN + video.INSET_HEIGHT,
                  x0:x0 + video.INSET_WIDTH]
    assert (inset == (0, 0, 200)).all()
    assert (frame[300:500, 50:400] == 100).all()  # the view itself, untouched
    # no overhead frame yet: a grey box, the view still shown
    empty = compose_frame(view, None, Captions())
    assert (empty[video.INSET_MARGIN + 5, x0 + 5] == 90).all()


def test_the_caption_band_changes_with_the_text():
    view = np.zeros((HEIGHT, WIDTH, 3), np.uint8)
    picking = compose_frame(view, None, Captions(dialog=DIALOG, action="picking up the blue cube"))
    dropping = compose_frame(view, None, Captions(dialog=DIALOG, action="dropping the blue cube"))
    silent = compose_frame(view, None, Captions(dialog=[], action="picking up the blue cube"))
    assert (_action_row(picking) != _action_row(dropping)).any()
    assert (picking[:HEIGHT] == dropping[:HEIGHT]).all()   # only the band changed
    text_rows = slice(HEIGHT, HEIGHT + 80)
    lit = (_band(picking)[:80] > 120).any(axis=2).sum()
    assert lit > 500 and (silent[text_rows] == video.BAND_RGB).all()
    # a long line is cut to the frame's width, never wrapped over the next one
    long = [CaptionLine(speaker="user", text="pick up " * 60)]
    frame = compose_frame(view, None, Captions(dialog=long))
    assert (frame[HEIGHT:, video.VIDEO_WIDTH - 8:] == video.BAND_RGB).all()


def test_dialog_rows_pair_questions_with_answers_and_keep_the_instruction():
    rows = video.dialog_rows(DIALOG, rows=5)
    assert [text for text, _ in rows] == ["You: put the blue cube in the right bin",
                                         "Robot: Will the right bin be open?   You: yes"]
    many = [DIALOG[0]] + [CaptionLine(speaker="robot", text=f"question {i}?") for i in range(9)]
    rows = video.dialog_rows(many, rows=5)
    assert len(rows) == 5 and rows[0][0].startswith("You: put")
    assert rows[1][0] == "..." and rows[-1][0] == "Robot: question 8?"
    assert video.dialog_rows([CaptionLine(speaker="user", text="caf\u00e9 \u2019ok\u2019")],
                             1)[0][0] == "You: caf? 'ok'"


def test_the_action_caption_says_the_bound_actions_in_words():
    request = ExecuteRequest(run_id="r", controller=one_cube_sort(), bindings=BINDINGS)
    caption = ActionCaption(request, SCENE)
    assert caption(_status([])) == "Now: watching the table"
    assert caption(_status(["pickup_right"])) == \
        "Now: picking up the blue cube with the right arm"
    assert caption(_status(["right_gripper"])) == "Now: holding the blue cube in the right arm"
    assert caption(_status(["drop_right", "right_gripper"])) == \
        "Now: dropping the blue cube into the right bin"
    assert caption(_status([])) == "Now: watching the table"          # released
    assert caption(_status([], state="done")) == "Done: every goal met"
    assert caption(_status([], state="violated", message="assumption violated")) == \
        "Stopped (violated): assumption violated"
    stacking = load_scene("stacking-03")
    cubes = [c.id for c in stacking.cubes]
    stack = ExecuteRequest(run_id="r", controller=one_cube_sort(), bindings=[
        ActionBinding(proposition="pickup_left", primitive="pickup", gripper="left",
                      object=cubes[0]),
        ActionBinding(proposition="stack_left", primitive="stack", gripper="left",
                      object=cubes[1])])
    caption = ActionCaption(stack, stacking)
    caption(_status(["pickup_left"]))
    said = caption(_status(["stack_left"]))
    assert said.startswith("Now: stacking the ") and " onto the " in said


# --- a recorded run's files (used by the robot core's recorded run) ----------------------------

def _robot_red(rgb):
    """Pixels of Baxter's red (a darker red than a cube's) under the scene's lights."""
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    return (r >= 70) & (r <= 190) & (r > 2.5 * np.maximum(g, b))


def _read_video(path):
    import cv2
    capture = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, bgr = capture.read()
        if not ok:
            break
        frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    return frames


def _inset(frame):
    x0 = video.INSET_X
    return frame[video.INSET_MARGIN:video.INSET_MARGIN + video.INSET_HEIGHT,
                 x0:x0 + video.INSET_WIDTH].astype(int)


def check_recorded_video(path, png, scene) -> None:
    """The video of a run of ``scene`` with DIALOG as its captions shows the whole robot from
    the viewer, the overhead camera as the inset, captions that follow the run, and its PNG
    is the viewer's last frame."""
    import cv2

    from services.robot.camera import frame_arrays
    from services.robot.world_model import scene_frame
    from services.robot.viewer import project

    frames = _read_video(path)
    assert len(frames) >= 10
    assert all(f.shape == (video.VIDEO_HEIGHT, video.VIDEO_WIDTH, 3) for f in frames)
    torso = np.array(project((0.0, 0.0, 0.3)))
    for frame in (frames[0], frames[-1]):
        red = _robot_red(frame[:HEIGHT])
        rows, cols = np.nonzero(red)
        assert len(rows) > 2500, "the robot's red arms are not in view"
        # both arms around the torso: red on either side of it, centred near it
        assert abs(cols.mean() - torso[0]) < 200 and abs(rows.mean() - torso[1]) < 200
        assert (cols < torso[0] - 60).sum() > 500 and (cols > torso[0] + 60).sum() > 500
    # The inset is the overhead camera's picture (the run starts in the world as loaded),
    # which the viewer's picture is not.
    overhead, _ = frame_arrays(scene_frame(scene))
    expected = cv2.resize(overhead, (video.INSET_WIDTH, video.INSET_HEIGHT),
                          interpolation=cv2.INTER_AREA).astype(int)
    assert np.abs(_inset(frames[0]) - expected).mean() < 12
    shrunk = cv2.resize(frames[0][:HEIGHT], (video.INSET_WIDTH, video.INSET_HEIGHT),
                        interpolation=cv2.INTER_AREA).astype(int)
    assert np.abs(shrunk - expected).mean() > 25
    # The dialog is in the band, and the action line says several things over the run.
    assert ((_band(frames[0])[:50] > 120).any(axis=2)).sum() > 300
    distinct = []
    for frame in frames:
        row = _action_row(frame)
        if all(np.abs(row - seen).mean() > 3 for seen in distinct):
            distinct.append(row)
    assert len(distinct) >= 3, "the action caption did not follow the run"
    # The PNG is the last frame: the viewer's, with the run's end in its caption.
    final = cv2.cvtColor(cv2.imread(str(png)), cv2.COLOR_BGR2RGB)
    assert final.shape == frames[-1].shape
    assert np.abs(final.astype(int) - frames[-1]).mean() < 6
    assert _robot_red(final[:HEIGHT]).sum() > 2500
    assert np.abs(_action_row(final) - _action_row(frames[0])).mean() > 3


def test_the_robots_visual_detail_is_drawn_by_the_viewer_alone():
    # Baxter's body, head, face and joint housings and the viewer's room touch nothing, weigh
    # nothing and never reach the overhead camera's picture: perception sees what it saw.
    import mujoco

    from services.robot import world_model
    from services.robot.baxter import VISUAL_GROUP
    from services.robot.camera import CameraRenderer
    from services.robot.viewer import ViewerRenderer

    def overhead_and_viewer(spec):
        model = spec.compile()
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        camera, viewer = CameraRenderer(model), ViewerRenderer(model)
        try:
            return camera.render(data), viewer.render(data)
        finally:
            camera.close()
            viewer.close()

    spec = world_model.build_spec(SCENE)
    model = spec.compile()
    detail = [g for g in range(model.ngeom) if model.geom_group[g] == VISUAL_GROUP]
    assert len(detail) > 30
    assert all(model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in detail)
    (rgb, depth), view = overhead_and_viewer(spec)
    bare = world_model.build_spec(SCENE)
    for geom in [g for g in bare.geoms if g.group == VISUAL_GROUP]:
        bare.delete(geom)
    (bare_rgb, bare_depth), bare_view = overhead_and_viewer(bare)
    # (the depth's near and far planes scale with the model's extent, which the wall changes)
    assert (rgb != bare_rgb).any(axis=2).sum() < 20
    assert np.allclose(depth, bare_depth, atol=1e-4)
    assert (view != bare_view).any(axis=2).mean() > 0.3    # the viewer does draw them
