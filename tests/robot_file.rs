//! The example robot file in examples/ is the default robot, so editing it is
//! a safe way to start a robot of your own.

use tendon_ik::robot::{RobotModel, RobotParams};

#[test]
fn example_robot_file_is_the_default_robot() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/robot.toml");
    let m = RobotModel::from_toml_file(&path).unwrap();
    assert_eq!(m.params(), &RobotParams::default());
}

#[test]
fn a_description_missing_a_field_is_refused_with_the_field_and_where_the_list_is() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/robot.toml");
    let full = std::fs::read_to_string(path).unwrap();
    let without: String = full
        .lines()
        .filter(|l| !l.starts_with("friction_coefficient"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(without, full, "the example names friction_coefficient");
    let e = RobotModel::from_toml_str(&without).unwrap_err().to_string();
    assert!(e.contains("missing field `friction_coefficient`"), "{e}");
    assert!(e.contains("examples/robot.toml"), "{e}");
}

#[test]
fn a_value_of_the_wrong_type_is_refused_with_its_line_and_key() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/robot.toml");
    let full = std::fs::read_to_string(path).unwrap();
    let line = full
        .lines()
        .position(|l| l.starts_with("n_joints"))
        .expect("the example names n_joints");
    let bad: String = full
        .lines()
        .map(|l| {
            if l.starts_with("n_joints") {
                "n_joints = -1\n".to_string()
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let e = RobotModel::from_toml_str(&bad).unwrap_err().to_string();
    assert!(
        e.contains(&format!("line {}, column 12 (`n_joints = -1`)", line + 1)),
        "{e}"
    );
    assert!(e.contains("expected usize"), "{e}");
}
