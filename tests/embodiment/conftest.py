import pytest


@pytest.fixture(scope="session")
def mjlab_g1_model():
    """mjlab's own compiled G1 tracking scene (plane + G1 with its actuators), its solver options applied."""
    from mjlab.asset_zoo.robots import get_g1_robot_cfg
    from mjlab.scene import Scene, SceneCfg
    from mjlab.tasks.tracking.config.g1.env_cfgs import unitree_g1_flat_tracking_env_cfg
    from mjlab.terrains import TerrainEntityCfg

    env_cfg = unitree_g1_flat_tracking_env_cfg()
    scene = Scene(SceneCfg(terrain=TerrainEntityCfg(terrain_type="plane"), entities={"robot": get_g1_robot_cfg()}, num_envs=1), device="cpu")
    model = scene.compile()
    env_cfg.sim.mujoco.apply(model)
    return model
