//! A synthetic stand-in for the robot's recorded reachability data.
//!
//! The paper trained its graspability classifier on data recorded on a PR2;
//! that data is not available. This generator draws object positions in the
//! robot's frame and labels each by a kinematic reach model of a two-armed
//! mobile manipulator with PR2-class dimensions, then flips a small share of
//! labels at random, so that a good classifier lands near the paper's 92%
//! rather than at 100%. The same seed gives the same bytes.

use rand::{Rng as _, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Dimensions of the reach model (metres, radians), after the PR2's published kinematics.
#[derive(Clone, Copy, Debug)]
pub struct ReachModel {
    /// Shoulder pan axes: x ahead of the base centre, |y| to each side.
    pub shoulder_x: f64,
    pub shoulder_y: f64,
    /// Shoulder height with the torso fully down; the torso height adds to it.
    pub shoulder_z: f64,
    /// Distances from the shoulder at which the gripper can take a pre-grasp pose.
    pub reach_min: f64,
    pub reach_max: f64,
    /// Pan range of the left arm (the right arm's is mirrored).
    pub pan_min: f64,
    pub pan_max: f64,
    /// Elevation of the object seen from the shoulder, below/above horizontal.
    pub elevation_min: f64,
    pub elevation_max: f64,
    /// Objects closer than this ahead of the base centre would hit the base.
    pub body_clearance: f64,
    /// Share of rows whose label is replaced by another class.
    pub label_noise: f64,
}

impl Default for ReachModel {
    fn default() -> Self {
        ReachModel {
            shoulder_x: -0.05,
            shoulder_y: 0.188,
            shoulder_z: 0.74,
            reach_min: 0.40,
            reach_max: 0.9,
            pan_min: -0.71,
            pan_max: 2.28,
            elevation_min: -1.0,
            elevation_max: 0.5,
            body_clearance: 0.35,
            label_noise: 0.02,
        }
    }
}

impl ReachModel {
    /// 0 unreachable, 1 left arm, 2 right arm (the nearer arm when both reach).
    pub fn label(&self, x: f64, y: f64, z: f64, torso: f64) -> u8 {
        if x < self.body_clearance {
            return 0;
        }
        let left = self.arm_reaches(x, y - self.shoulder_y, z, torso, 1.0);
        let right = self.arm_reaches(x, y + self.shoulder_y, z, torso, -1.0);
        match (left, right) {
            (true, true) => {
                if y >= 0.0 {
                    1
                } else {
                    2
                }
            }
            (true, false) => 1,
            (false, true) => 2,
            (false, false) => 0,
        }
    }

    /// `dy` is measured from the arm's shoulder; `side` is +1 left, -1 right.
    fn arm_reaches(&self, x: f64, dy: f64, z: f64, torso: f64, side: f64) -> bool {
        let dx = x - self.shoulder_x;
        let dz = z - (self.shoulder_z + torso);
        let dist = (dx * dx + dy * dy + dz * dz).sqrt();
        let pan = (side * dy).atan2(dx);
        let elevation = dz.atan2(dx.hypot(dy));
        (self.reach_min..=self.reach_max).contains(&dist)
            && (self.pan_min..=self.pan_max).contains(&pan)
            && (self.elevation_min..=self.elevation_max).contains(&elevation)
    }
}

/// `rows` rows of `x,y,z,bearing,torso,class` with a header line, in memory
/// (the tests'; `fsac data` streams them).
#[cfg(test)]
pub fn reachability_csv(rows: usize, seed: u64, model: &ReachModel) -> String {
    let mut out = Vec::new();
    // Writing into a `Vec` cannot fail.
    let _ = write_reachability_csv(rows, seed, model, &mut out);
    String::from_utf8(out).unwrap_or_default()
}

/// The bytes of [`reachability_csv`], written row by row into `out` (in
/// memory bounded by one row, whatever `rows` is).
pub fn write_reachability_csv(
    rows: usize,
    seed: u64,
    model: &ReachModel,
    out: &mut dyn std::io::Write,
) -> std::io::Result<()> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    out.write_all(b"x,y,z,bearing,torso,class\n")?;
    for _ in 0..rows {
        // Round first so that the label describes exactly the numbers written.
        let x = round4(rng.random_range(0.0..1.2));
        let y = round4(rng.random_range(-0.9..0.9));
        let z = round4(rng.random_range(0.70..0.82));
        let torso = round4(rng.random_range(0.012..0.3));
        let bearing = round4(y.atan2(x));
        let mut class = model.label(x, y, z, torso);
        if rng.random::<f64>() < model.label_noise {
            class = (class + rng.random_range(1..3u8)) % 3;
        }
        writeln!(out, "{x:.4},{y:.4},{z:.4},{bearing:.4},{torso:.4},{class}")?;
    }
    Ok(())
}

fn round4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_bytes_and_all_classes_present() {
        let model = ReachModel::default();
        let a = reachability_csv(872, 7, &model);
        assert_eq!(a, reachability_csv(872, 7, &model));
        assert_eq!(a.lines().count(), 873);
        for class in ["0", "1", "2"] {
            let n = a
                .lines()
                .skip(1)
                .filter(|l| l.ends_with(&format!(",{class}")))
                .count();
            assert!(n > 100, "class {class} has only {n} rows");
        }
    }

    #[test]
    fn an_object_just_ahead_at_shoulder_height_is_reachable_by_the_nearer_arm() {
        let model = ReachModel::default();
        assert_eq!(model.label(0.6, 0.3, 0.75, 0.1), 1);
        assert_eq!(model.label(0.6, -0.3, 0.75, 0.1), 2);
        assert_eq!(model.label(1.5, 0.0, 0.75, 0.1), 0);
        assert_eq!(model.label(0.1, 0.0, 0.75, 0.1), 0);
    }
}
