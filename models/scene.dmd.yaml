# Drake model directives: the UR5e (with its suction cup, part of ur5e.urdf) welded to
# the world. The world is ROS's base_link: X_W_base = Rz(pi).
# The apple pendulum is added at run time (drake_duallqr.models.add_apple_pendulum),
# because its rest pose comes from the goal.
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
