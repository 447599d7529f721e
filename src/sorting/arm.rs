//! The Franka Emika Panda: forward kinematics from its published (modified, Craig) DH
//! parameters, and inverse kinematics for a gripper pointing straight down.
//!
//! Frames: metres, the robot's base at the origin, x forward over the table, y to the
//! robot's left, z up.

/// The arm's joints.
pub const JOINTS: usize = 7;

/// Joint angles in radians.
pub type Joints = [f64; JOINTS];

/// A point or direction in the base frame.
pub type Vec3 = [f64; 3];

/// `(a, d, alpha)` of joints 1 to 7 (Franka's documentation).
const DH: [(f64, f64, f64); JOINTS] = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -std::f64::consts::FRAC_PI_2),
    (0.0, 0.316, std::f64::consts::FRAC_PI_2),
    (0.0825, 0.0, std::f64::consts::FRAC_PI_2),
    (-0.0825, 0.384, -std::f64::consts::FRAC_PI_2),
    (0.0, 0.0, std::f64::consts::FRAC_PI_2),
    (0.088, 0.0, std::f64::consts::FRAC_PI_2),
];

/// Joint 7 to the flange.
const FLANGE: f64 = 0.107;
/// The flange to the point between the fingertips.
const FINGERTIPS: f64 = 0.1034;

/// The joint limits (radians), lower and upper.
pub const LIMITS: [(f64, f64); JOINTS] = [
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
];

/// The arm's usual ready pose, gripper down in front of the base.
pub const READY: Joints = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// A rigid transform: rotation (row-major) and translation.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transform {
    rotation: [[f64; 3]; 3],
    translation: Vec3,
}

impl Transform {
    const IDENTITY: Self = Self {
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0; 3],
    };

    /// One modified-DH link: rotate about x by `alpha`, move `a` along x, rotate about
    /// z by `theta`, move `d` along z.
    fn link(a: f64, d: f64, alpha: f64, theta: f64) -> Self {
        let (sa, ca) = alpha.sin_cos();
        let (st, ct) = theta.sin_cos();
        Self {
            rotation: [[ct, -st, 0.0], [st * ca, ct * ca, -sa], [st * sa, ct * sa, ca]],
            translation: [a, -sa * d, ca * d],
        }
    }

    fn then(&self, next: &Self) -> Self {
        let r = &self.rotation;
        let mut rotation = [[0.0; 3]; 3];
        for (i, row) in rotation.iter_mut().enumerate() {
            for (j, value) in row.iter_mut().enumerate() {
                *value = (0..3).map(|k| r[i][k] * next.rotation[k][j]).sum();
            }
        }
        Self { rotation, translation: self.apply(next.translation) }
    }

    fn apply(&self, p: Vec3) -> Vec3 {
        let r = &self.rotation;
        std::array::from_fn(|i| {
            r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + self.translation[i]
        })
    }

    fn z_axis(&self) -> Vec3 {
        std::array::from_fn(|i| self.rotation[i][2])
    }
}

/// Where the arm is for some joint angles.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// The base, each joint's frame origin (1 to 7), the flange and the fingertips:
    /// the arm drawn as a polyline.
    pub points: Vec<Vec3>,
    /// The direction the gripper points (from the flange to the fingertips).
    pub approach: Vec3,
}

impl Pose {
    /// The point between the fingertips.
    pub fn tip(&self) -> Vec3 {
        self.points.last().copied().unwrap_or_default()
    }
}

/// Forward kinematics.
pub fn pose(joints: &Joints) -> Pose {
    let mut frame = Transform::IDENTITY;
    let mut points = vec![frame.translation];
    for (&(a, d, alpha), &theta) in DH.iter().zip(joints) {
        frame = frame.then(&Transform::link(a, d, alpha, theta));
        points.push(frame.translation);
    }
    for length in [FLANGE, FINGERTIPS] {
        frame = frame.then(&Transform::link(0.0, length, 0.0, 0.0));
        points.push(frame.translation);
    }
    Pose { points, approach: frame.z_axis() }
}

/// Inverse kinematics did not reach the target.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "the arm cannot reach [{:.3}, {:.3}, {:.3}] with the gripper down (off by {miss_m:.4} m)",
    target[0],
    target[1],
    target[2]
)]
pub struct Unreachable {
    pub target: Vec3,
    pub miss_m: f64,
}

/// How close inverse kinematics must come (metres, and radians of tilt).
const IK_TOLERANCE: f64 = 1e-5;
const IK_ITERATIONS: usize = 200;
const DAMPING: f64 = 0.05;

/// Joint angles that put the fingertips at `target` with the gripper pointing straight
/// down, starting from `seed` (a nearby solution keeps a trajectory's joints smooth).
/// Damped least squares on the position and the tilt, within the joint limits.
pub fn reach(target: Vec3, seed: &Joints) -> Result<Joints, Unreachable> {
    let mut joints = *seed;
    for _ in 0..IK_ITERATIONS {
        let error = task_error(&joints, target);
        if norm(&error) < IK_TOLERANCE {
            return Ok(joints);
        }
        let jacobian = numeric_jacobian(&joints, target, &error);
        let step = damped_step(&jacobian, &error);
        for ((joint, delta), &(low, high)) in joints.iter_mut().zip(step).zip(&LIMITS) {
            *joint = (*joint + delta).clamp(low, high);
        }
    }
    let tip = pose(&joints).tip();
    let miss_m = norm(&std::array::from_fn::<f64, 3, _>(|i| target[i] - tip[i]));
    if norm(&task_error(&joints, target)) < IK_TOLERANCE * 10.0 {
        Ok(joints)
    } else {
        Err(Unreachable { target, miss_m })
    }
}

/// Position error, then tilt error (the approach axis crossed with straight down).
fn task_error(joints: &Joints, target: Vec3) -> [f64; 6] {
    let pose = pose(joints);
    let tip = pose.tip();
    let [ax, ay, az] = pose.approach;
    let down = [0.0, 0.0, -1.0];
    let tilt =
        [ay * down[2] - az * down[1], az * down[0] - ax * down[2], ax * down[1] - ay * down[0]];
    [target[0] - tip[0], target[1] - tip[1], target[2] - tip[2], -tilt[0], -tilt[1], -tilt[2]]
}

/// How the task error falls as each joint moves: `J[i][j] = -d error_i / d q_j`.
fn numeric_jacobian(joints: &Joints, target: Vec3, error: &[f64; 6]) -> [[f64; JOINTS]; 6] {
    const H: f64 = 1e-7;
    let mut jacobian = [[0.0; JOINTS]; 6];
    for j in 0..JOINTS {
        let mut moved = *joints;
        moved[j] += H;
        let moved_error = task_error(&moved, target);
        for i in 0..6 {
            jacobian[i][j] = (error[i] - moved_error[i]) / H;
        }
    }
    jacobian
}

/// `J^T (J J^T + lambda^2 I)^-1 e`.
fn damped_step(jacobian: &[[f64; JOINTS]; 6], error: &[f64; 6]) -> Joints {
    let mut system = [[0.0; 7]; 6];
    for i in 0..6 {
        for k in 0..6 {
            system[i][k] = (0..JOINTS).map(|j| jacobian[i][j] * jacobian[k][j]).sum();
        }
        system[i][i] += DAMPING * DAMPING;
        system[i][6] = error[i];
    }
    let y = solve(system);
    std::array::from_fn(|j| (0..6).map(|i| jacobian[i][j] * y[i]).sum())
}

/// Gaussian elimination with partial pivoting of a 6 x 6 system (augmented); the
/// damping keeps it positive definite.
fn solve(mut m: [[f64; 7]; 6]) -> [f64; 6] {
    for col in 0..6 {
        let pivot = (col..6).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()));
        m.swap(col, pivot.unwrap_or(col));
        let pivot_row = m[col];
        for row in &mut m[col + 1..] {
            let factor = row[col] / pivot_row[col];
            for (value, pivot_value) in row[col..].iter_mut().zip(&pivot_row[col..]) {
                *value -= factor * pivot_value;
            }
        }
    }
    let mut x = [0.0; 6];
    for row in (0..6).rev() {
        let rest: f64 = (row + 1..6).map(|k| m[row][k] * x[k]).sum();
        x[row] = (m[row][6] - rest) / m[row][row];
    }
    x
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_zero_pose_stands_up_at_the_published_offsets() {
        let tip = pose(&[0.0; JOINTS]).tip();
        // Straight up, elbow offsets cancelling: x = 0.088, z = 0.333 + 0.316 + 0.384 - 0.107 - 0.1034.
        assert!((tip[0] - 0.088).abs() < 1e-9, "{tip:?}");
        assert!(tip[1].abs() < 1e-9, "{tip:?}");
        assert!((tip[2] - (0.333 + 0.316 + 0.384 - FLANGE - FINGERTIPS)).abs() < 1e-9, "{tip:?}");
    }

    #[test]
    fn the_ready_pose_points_down_in_front_of_the_base() {
        let pose = pose(&READY);
        let tip = pose.tip();
        assert!(tip[0] > 0.25 && tip[0] < 0.35 && tip[1].abs() < 1e-3, "{tip:?}");
        assert!(pose.approach[2] < -0.999, "{:?}", pose.approach);
    }

    #[test]
    fn reach_puts_the_tip_on_table_targets_gripper_down() {
        for target in [[0.5, 0.2, 0.05], [0.6, -0.15, 0.2], [0.35, -0.45, 0.35]] {
            let joints = reach(target, &READY).unwrap();
            let pose = pose(&joints);
            let tip = pose.tip();
            for i in 0..3 {
                assert!((tip[i] - target[i]).abs() < 1e-4, "{target:?} -> {tip:?}");
            }
            assert!(pose.approach[2] < -0.999);
            for (q, (low, high)) in joints.iter().zip(LIMITS) {
                assert!((low..=high).contains(q));
            }
        }
    }

    #[test]
    fn an_unreachable_target_says_how_far_off() {
        let error = reach([2.0, 0.0, 0.1], &READY).unwrap_err();
        assert!(error.miss_m > 0.5, "{error}");
        assert!(error.to_string().contains("cannot reach [2.000, 0.000, 0.100]"));
    }
}
