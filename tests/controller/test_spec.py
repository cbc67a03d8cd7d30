"""The one policy-spec grammar: parsing, clear errors, and controllers that carry their actuation model."""

import numpy as np
import pytest

from omniclone.controller.base import HoldController, JointReplayController
from omniclone.controller.spec import ControllerSpecError, build_controller, parse_controller_spec
from omniclone.embodiment.actuation import MJLAB_ACTUATION, actuation_of


def test_the_grammar_parses_every_kind(tmp_path):
    f = tmp_path / "p.onnx"
    f.write_bytes(b"")
    assert parse_controller_spec("default").kind == "default"
    assert parse_controller_spec("hold").kind == "hold" and parse_controller_spec("replay").kind == "replay"
    assert parse_controller_spec(f"tracker:{f}").path == str(f)
    assert parse_controller_spec(str(f)).kind == "tracker"
    s = parse_controller_spec(f"twist2:{f}?drift=3&lookahead=2")
    assert (s.kind, s.options, s.name) == ("twist2", {"drift": 3, "lookahead": 2}, "twist2-p-drift3-lookahead2")
    m = parse_controller_spec("module:omniclone.controller.base:HoldController")
    assert (m.kind, m.path) == ("module", "omniclone.controller.base:HoldController")
    assert parse_controller_spec("omniclone.controller.base:HoldController").kind == "module"
    assert parse_controller_spec("oracle", extra_kinds=("oracle",)).kind == "oracle"


@pytest.mark.parametrize("text, message", [
    ("bogus", "unknown policy spec 'bogus'"),
    ("tracker", "tracker needs a file"),
    ("twist2:/no/such.onnx", "no such file /no/such.onnx"),
    ("hold:x.onnx", "hold takes no file"),
    ("default?drift=1", r"unknown option\(s\) \['drift'\]; default takes none"),
    ("oracle", "unknown policy spec 'oracle'"),
])
def test_bad_specs_say_what_is_wrong(text, message):
    with pytest.raises(ControllerSpecError, match=message):
        parse_controller_spec(text)


def test_built_controllers_carry_their_actuation(shared_data):
    assert isinstance(build_controller("hold"), HoldController) and actuation_of(build_controller("hold")) is MJLAB_ACTUATION
    assert isinstance(build_controller("replay"), JointReplayController)
    assert isinstance(build_controller("module:omniclone.controller.base:HoldController"), HoldController)
    with pytest.raises(ControllerSpecError, match="cannot be loaded"):
        build_controller("module:omniclone.controller.base:NoSuchClass")
    with pytest.raises(ControllerSpecError, match="does not implement"):
        build_controller("module:collections:OrderedDict")
    twist2 = shared_data / "baselines" / "twist2_1017_20k.onnx"
    if not twist2.is_file():
        pytest.skip("TWIST2 is not in ../shared/data/baselines")
    c = build_controller(f"twist2:{twist2}?drift=3")
    assert c.drift_correction == 3.0 and c.speed == 1.0 and c.actuation.name == "twist2"
    assert build_controller(f"twist2:{twist2}?drift=3&speed=1.3").speed == 1.3
    with pytest.raises(ValueError, match="speed must be > 0"):
        build_controller(f"twist2:{twist2}?speed=0")
    np.testing.assert_array_equal(c.actuation.kp[:6], [100, 100, 100, 150, 40, 40])
    assert actuation_of(build_controller("default")).name in ("mjlab", "twist2")


def test_omniclone_g1_and_teleop_accept_the_grammar_and_the_old_names(shared_data):
    from omniclone.collect.config_omniclone_g1 import CONTROLLER_FLAGS
    from omniclone.controller.spec import make_controller

    def robot_controller(name, checkpoint=None):  # as omniclone_g1 calls it
        return make_controller(name, checkpoint, where=CONTROLLER_FLAGS)

    def teleop_controller(spec):  # as teleop serve calls it
        return make_controller(spec, where="--")[1]

    assert robot_controller("joint_replay")[0] == "replay" and robot_controller("auto")[0] == "default"
    assert robot_controller("hold")[0] == "hold"
    assert isinstance(teleop_controller("hold"), HoldController)
    with pytest.raises(ValueError, match="checkpoint='x.onnx' needs controller=tracker"):
        robot_controller("hold", "x.onnx")
    with pytest.raises(ValueError, match="robot.controller: unknown policy spec"):
        robot_controller("bogus")
    twist2 = shared_data / "baselines" / "twist2_1017_20k.onnx"
    if twist2.is_file():
        name, c = robot_controller(f"twist2:{twist2}")
        assert name == "twist2-twist2_1017_20k" and c.actuation.name == "twist2"
        assert teleop_controller(f"twist2:{twist2}?drift=2").drift_correction == 2.0
