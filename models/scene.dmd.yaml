# Drake model directives: the UR5e (with its suction cup, part of ur5e.urdf) welded to
# the world. The world is ROS's base_link: X_W_base = Rz(pi) (the same matrix as
# drake_duallqr.ur5e.constants.X_W_BASE, which tests/ur5e/test_plant.py checks).
# Every plant with the arm is made from this file: drake_duallqr.ur5e.plant.add_ur5e
# (the arm-only plant of the IK and the kinematics, the grasp scene's plant, the
# visualizer's), which may set the weld's X_PC (the base pose) from its caller. The apple
# pendulum is added in code (drake_duallqr.scenes.grasp), because its rest pose moves
# per run (a Context parameter).
# Load with: ProcessModelDirectives(LoadModelDirectives(model_path("scene.dmd.yaml")),
# plant, parser) after registering the package (see drake_duallqr.models).
directives:
- add_model:
    name: ur5e
    file: package://drake_duallqr_models/ur5e.urdf
- add_weld:
    parent: world
    child: ur5e::base
    X_PC:
      translation: [0, 0, 0]
      rotation: !Rpy { deg: [0.0, 0.0, 180.0] }
