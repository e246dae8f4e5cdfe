//! The example robot file in examples/ is the default robot, so editing it is
//! a safe way to start a robot of your own.

use tendon_ik::robot::{RobotModel, RobotParams};

#[test]
fn example_robot_file_is_the_default_robot() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/robot.toml");
    let m = RobotModel::from_toml_file(&path).unwrap();
    assert_eq!(m.params(), &RobotParams::default());
}
