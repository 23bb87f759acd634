//! URDF reading (urdf-rs 0.10), forward kinematics and centre of mass. This module owns the
//! kinematic tree walk: it finds the root link (the one that is no joint's child), places every
//! link in the world frame for a given joint configuration, with the root at the origin, and
//! sums the `<inertial>` masses. Geometry is not loaded: meshes (`package://`) are never read.
//!
//! Conventions (URDF): a joint maps its parent frame to its child frame by
//! `T(origin.xyz) · R(origin.rpy) · M(q)`, where `R = Rz(yaw) · Ry(pitch) · Rx(roll)` and
//! `M(q)` is a rotation by `q` about `axis` for revolute and continuous joints, a translation
//! by `q` along `axis` for prismatic joints and the identity for every other type.

use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};
use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use super::error::RobotError;

/// A URDF evaluated at one joint configuration: world frames of all links (root at the
/// origin), total mass and centre of mass.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfSummary {
    /// The `name` attribute of `<robot>`.
    pub name: String,
    /// The root link (the only link that is no joint's child); its frame is the world frame.
    pub root_link: String,
    /// Sum of the `<inertial>` masses, kg (a link without `<inertial>` counts as 0 kg).
    pub mass_kg: f64,
    /// Centre of mass in the world frame (root link at the origin), metres.
    pub com_m: [f64; 3],
    /// World transform of every link frame (maps link coordinates to world coordinates).
    pub link_frames: BTreeMap<String, Isometry3<f64>>,
    /// Names of the joints that take a position (revolute, continuous, prismatic), in file
    /// order.
    pub movable_joints: Vec<String>,
}

impl UrdfSummary {
    /// Reads the URDF at `path` and evaluates it at `joint_positions` (joint name → angle in
    /// radians, or displacement in metres for prismatic joints; absent joints are at 0, mimic
    /// joints follow their master when absent).
    pub fn load(
        path: &Path,
        joint_positions: &BTreeMap<String, f64>,
    ) -> Result<UrdfSummary, RobotError> {
        let robot = read(path, None)?;
        UrdfSummary::from_robot(&robot, joint_positions, path)
    }

    /// Evaluates an already parsed URDF at `joint_positions` (see [`UrdfSummary::load`]);
    /// `path` only labels errors.
    pub fn from_robot(
        robot: &urdf_rs::Robot,
        joint_positions: &BTreeMap<String, f64>,
        path: &Path,
    ) -> Result<UrdfSummary, RobotError> {
        forward_kinematics(robot, joint_positions).map_err(|message| RobotError::Urdf {
            path: path.to_path_buf(),
            referenced_by: None,
            message,
        })
    }

    /// World transform of `link`, if the URDF has that link.
    pub fn frame(&self, link: &str) -> Option<&Isometry3<f64>> {
        self.link_frames.get(link)
    }
}

/// Reads and parses a URDF file. `referenced_by` is the TOML file that names it, for messages.
pub(crate) fn read(
    path: &Path,
    referenced_by: Option<&Path>,
) -> Result<urdf_rs::Robot, RobotError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(source) => {
            return Err(match referenced_by {
                Some(toml) => RobotError::UrdfIo {
                    path: toml.to_path_buf(),
                    urdf: path.to_path_buf(),
                    source,
                },
                None => RobotError::Io {
                    path: path.to_path_buf(),
                    source,
                },
            });
        }
    };
    urdf_rs::read_from_string(&text).map_err(|e| RobotError::Urdf {
        path: path.to_path_buf(),
        referenced_by: referenced_by.map(Path::to_path_buf),
        message: e.to_string(),
    })
}

/// The joint whose child is `link`, if any (none for the root).
pub(super) fn parent_joint<'a>(
    robot: &'a urdf_rs::Robot,
    link: &str,
) -> Option<&'a urdf_rs::Joint> {
    robot.joints.iter().find(|j| j.child.link == link)
}

/// True for the joint types that take a position.
pub(crate) fn is_movable(joint_type: &urdf_rs::JointType) -> bool {
    matches!(
        joint_type,
        urdf_rs::JointType::Revolute
            | urdf_rs::JointType::Continuous
            | urdf_rs::JointType::Prismatic
    )
}

/// `T(xyz) · Rz(yaw) · Ry(pitch) · Rx(roll)`.
pub(crate) fn pose_to_isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), roll);
    Isometry3::from_parts(Translation3::new(x, y, z), rotation)
}

/// Position of `joint` in `q`, falling back on its mimic master, then on 0.
fn joint_position(joint: &urdf_rs::Joint, q: &BTreeMap<String, f64>) -> f64 {
    if let Some(v) = q.get(&joint.name) {
        return *v;
    }
    if let Some(mimic) = &joint.mimic {
        if let Some(master) = q.get(&mimic.joint) {
            return mimic.multiplier.unwrap_or(1.0) * master + mimic.offset.unwrap_or(0.0);
        }
        return mimic.offset.unwrap_or(0.0);
    }
    0.0
}

/// The motion `M(q)` of a joint.
fn joint_motion(joint: &urdf_rs::Joint, q: f64) -> Result<Isometry3<f64>, String> {
    if !is_movable(&joint.joint_type) {
        return Ok(Isometry3::identity());
    }
    let axis = Vector3::from(joint.axis.xyz.0);
    if !axis.iter().all(|a| a.is_finite()) {
        return Err(format!("joint `{}`: non-finite axis", joint.name));
    }
    let axis =
        Unit::try_new(axis, 1e-12).ok_or_else(|| format!("joint `{}`: zero axis", joint.name))?;
    Ok(match joint.joint_type {
        urdf_rs::JointType::Prismatic => Isometry3::from_parts(
            Translation3::from(axis.into_inner() * q),
            UnitQuaternion::identity(),
        ),
        _ => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&axis, q),
        ),
    })
}

/// Walks the tree from the root and sums the masses. Errors are plain messages.
fn forward_kinematics(
    robot: &urdf_rs::Robot,
    q: &BTreeMap<String, f64>,
) -> Result<UrdfSummary, String> {
    // Links, unique names.
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (i, link) in robot.links.iter().enumerate() {
        if link_index.insert(link.name.as_str(), i).is_some() {
            return Err(format!("link `{}` is defined twice", link.name));
        }
    }
    if robot.links.is_empty() {
        return Err("the URDF has no links".to_string());
    }

    // Joints: unique names, existing links, one parent joint per link.
    let mut joint_names: HashSet<&str> = HashSet::new();
    let mut parent_of: HashMap<&str, &str> = HashMap::new();
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    for joint in &robot.joints {
        if !joint_names.insert(joint.name.as_str()) {
            return Err(format!("joint `{}` is defined twice", joint.name));
        }
        for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !link_index.contains_key(link.as_str()) {
                return Err(format!(
                    "joint `{}`: {role} link `{link}` is not defined",
                    joint.name
                ));
            }
        }
        if let Some(other) = parent_of.insert(joint.child.link.as_str(), joint.name.as_str()) {
            return Err(format!(
                "link `{}` is the child of two joints (`{other}` and `{}`)",
                joint.child.link, joint.name
            ));
        }
        children
            .entry(joint.parent.link.as_str())
            .or_default()
            .push(joint);
    }

    // Joint configuration: every named joint must exist and take a position.
    for (name, value) in q {
        let Some(joint) = robot.joints.iter().find(|j| &j.name == name) else {
            return Err(format!(
                "joint `{name}` in the configuration is not in the URDF"
            ));
        };
        if !is_movable(&joint.joint_type) {
            return Err(format!(
                "joint `{name}` in the configuration is {:?}, not revolute, continuous or prismatic",
                joint.joint_type
            ));
        }
        if !value.is_finite() {
            return Err(format!("joint `{name}`: non-finite position {value}"));
        }
    }

    // Root.
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !parent_of.contains_key(l))
        .collect();
    let root = match roots.as_slice() {
        [root] => *root,
        [] => return Err("no root link: every link is a joint's child (a cycle)".to_string()),
        _ => {
            return Err(format!(
                "several root links (links that are no joint's child): {}",
                roots.join(", ")
            ));
        }
    };

    // Breadth-first walk.
    let mut frames: BTreeMap<String, Isometry3<f64>> = BTreeMap::new();
    frames.insert(root.to_string(), Isometry3::identity());
    let mut queue: VecDeque<(&str, Isometry3<f64>)> =
        VecDeque::from([(root, Isometry3::identity())]);
    while let Some((link, x_link)) = queue.pop_front() {
        for joint in children.get(link).map(Vec::as_slice).unwrap_or(&[]) {
            let motion = joint_motion(joint, joint_position(joint, q))?;
            let x_child = x_link * pose_to_isometry(&joint.origin) * motion;
            if frames.insert(joint.child.link.clone(), x_child).is_some() {
                return Err(format!("link `{}` is reached twice", joint.child.link));
            }
            queue.push_back((joint.child.link.as_str(), x_child));
        }
    }
    if frames.len() != robot.links.len() {
        let unreachable: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| !frames.contains_key(*l))
            .collect();
        return Err(format!(
            "links not connected to the root `{root}` (a cycle?): {}",
            unreachable.join(", ")
        ));
    }

    // Mass and centre of mass.
    let mut mass_kg = 0.0;
    let mut moment = Vector3::zeros();
    for link in &robot.links {
        let m = link.inertial.mass.value;
        if !m.is_finite() || m < 0.0 {
            return Err(format!(
                "link `{}`: mass {m} is negative or not finite",
                link.name
            ));
        }
        if m == 0.0 {
            continue;
        }
        let c_local = Point3::from(Vector3::from(link.inertial.origin.xyz.0));
        if !c_local.coords.iter().all(|v| v.is_finite()) {
            return Err(format!("link `{}`: non-finite inertial origin", link.name));
        }
        let x = frames
            .get(&link.name)
            .ok_or_else(|| format!("link `{}` has no frame", link.name))?;
        moment += m * (x * c_local).coords;
        mass_kg += m;
    }
    if mass_kg <= 0.0 {
        return Err("total mass is zero: no link has an <inertial> mass".to_string());
    }
    let com = moment / mass_kg;

    Ok(UrdfSummary {
        name: robot.name.clone(),
        root_link: root.to_string(),
        mass_kg,
        com_m: [com.x, com.y, com.z],
        link_frames: frames,
        movable_joints: robot
            .joints
            .iter()
            .filter(|j| is_movable(&j.joint_type))
            .map(|j| j.name.clone())
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINKS: &str = r#"
        <robot name="two_links">
          <link name="base">
            <inertial><mass value="2.0"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
          </link>
          <link name="upper">
            <inertial>
              <origin xyz="0 0 -0.5"/>
              <mass value="1.0"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
            </inertial>
          </link>
          <link name="lower">
            <inertial>
              <origin xyz="0 0 -0.25"/>
              <mass value="1.0"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
            </inertial>
          </link>
          <link name="tip"/>
          <joint name="shoulder" type="revolute">
            <origin xyz="0 0.1 0"/>
            <parent link="base"/><child link="upper"/>
            <axis xyz="0 1 0"/>
            <limit lower="-3" upper="3" effort="10" velocity="1"/>
          </joint>
          <joint name="elbow" type="revolute">
            <origin xyz="0 0 -1"/>
            <parent link="upper"/><child link="lower"/>
            <axis xyz="0 1 0"/>
            <limit lower="-3" upper="3" effort="10" velocity="1"/>
          </joint>
          <joint name="tip_joint" type="fixed">
            <origin xyz="0 0 -0.5"/>
            <parent link="lower"/><child link="tip"/>
          </joint>
        </robot>"#;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    fn eval(q: &[(&str, f64)]) -> UrdfSummary {
        let robot = urdf_rs::read_from_string(TWO_LINKS).expect("test URDF parses");
        let q: BTreeMap<String, f64> = q.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        UrdfSummary::from_robot(&robot, &q, Path::new("two_links.urdf")).expect("FK succeeds")
    }

    fn position(s: &UrdfSummary, link: &str) -> [f64; 3] {
        let t = s.frame(link).expect("link exists").translation.vector;
        [t.x, t.y, t.z]
    }

    #[test]
    fn two_link_chain_at_zero() {
        let s = eval(&[]);
        assert_eq!(s.root_link, "base");
        assert!(close(position(&s, "lower"), [0.0, 0.1, -1.0]));
        assert!(close(position(&s, "tip"), [0.0, 0.1, -1.5]));
        assert!((s.mass_kg - 4.0).abs() < 1e-12);
        // (2*0 + 1*(-0.5) + 1*(-1.25)) / 4, y = (1*0.1 + 1*0.1) / 4
        assert!(close(s.com_m, [0.0, 0.05, -0.4375]));
    }

    #[test]
    fn two_link_chain_bent() {
        // Ry(+90°) maps -z to -x: the upper link points backwards, then the elbow at -90°
        // brings the lower link back to pointing down.
        let h = std::f64::consts::FRAC_PI_2;
        let s = eval(&[("shoulder", h), ("elbow", -h)]);
        assert!(close(position(&s, "lower"), [-1.0, 0.1, 0.0]));
        assert!(close(position(&s, "tip"), [-1.0, 0.1, -0.5]));
        // Only the shoulder bent: the tip continues along -x.
        let s = eval(&[("shoulder", h)]);
        assert!(close(position(&s, "tip"), [-1.5, 0.1, 0.0]));
    }

    #[test]
    fn rpy_is_z_then_y_then_x() {
        let pose = urdf_rs::Pose {
            xyz: urdf_rs::Vec3([0.0, 0.0, 0.0]),
            rpy: urdf_rs::Vec3([0.3, -0.2, 1.1]),
        };
        let r = pose_to_isometry(&pose).rotation.to_rotation_matrix();
        let (c1, s1) = (1.1f64.cos(), 1.1f64.sin());
        let (c2, s2) = ((-0.2f64).cos(), (-0.2f64).sin());
        let (c3, s3) = (0.3f64.cos(), 0.3f64.sin());
        // First column of Rz(y) Ry(p) Rx(r).
        let expected = [c1 * c2, s1 * c2, -s2];
        let col = r.matrix().column(0);
        assert!(close([col[0], col[1], col[2]], expected));
        // Last row: [-sin p, cos p sin r, cos p cos r].
        let row = r.matrix().row(2);
        assert!(close([row[0], row[1], row[2]], [-s2, c2 * s3, c2 * c3]));
    }

    #[test]
    fn unknown_or_fixed_joint_in_configuration_is_an_error() {
        let robot = urdf_rs::read_from_string(TWO_LINKS).expect("test URDF parses");
        let p = Path::new("two_links.urdf");
        let q = BTreeMap::from([("wrist".to_string(), 0.1)]);
        let e = UrdfSummary::from_robot(&robot, &q, p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("two_links.urdf") && e.contains("`wrist`"), "{e}");
        let q = BTreeMap::from([("tip_joint".to_string(), 0.1)]);
        let e = UrdfSummary::from_robot(&robot, &q, p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`tip_joint`"), "{e}");
    }

    #[test]
    fn two_roots_are_an_error() {
        let text = TWO_LINKS.replace(
            "<link name=\"tip\"/>",
            "<link name=\"tip\"/><link name=\"stray\"/>",
        );
        let robot = urdf_rs::read_from_string(&text).expect("test URDF parses");
        let e = UrdfSummary::from_robot(&robot, &BTreeMap::new(), Path::new("x.urdf"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("stray"), "{e}");
    }
}
