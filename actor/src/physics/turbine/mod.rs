//! The wind turbine model of docs/physics/turbine.md: power and thrust tables, the yaw law, rotor
//! quadrature, induction and the yaw actuator limit.
//!
//! * **Tables.** Power `P_tab(u)` and thrust coefficient `Ct_tab(u)` are piecewise linear in the wind
//!   speed over an augmented table: outside the operating range the turbine idles with power 0 and
//!   `Ct = Ct_idle` (0.059 for the DTU 10 MW), reached through a 1e−8 m/s wide ramp at cut-in and
//!   cut-out, `{0, u_in − 1e−8, u_in, …, u_out, u_out + 1e−8, 100}`. Beyond the table ends the end
//!   values hold.
//! * **Yaw law.** With `u` the rotor-averaged wind along the mean direction and `γ` the yaw
//!   misalignment, `u_n = u cos γ`, `P = P_tab(u_n)` and `Ct = Ct_tab(u_n) cos²γ`.
//! * **Induction** (Madsen et al. 2020): `a(Ct) = 0.2460 Ct + 0.0586 Ct² + 0.0883 Ct³`.
//! * **Rotor averaging** uses the 7-point circular Gauss quadrature [`CGI7_NODES`].
//! * **Yaw actuator:** at most [`MAX_YAW_RATE_DEG_PER_S`].
//!
//! A turbine is data: [`Turbine::dtu10mw`] is built from the table shipped in `actor/data/`, and
//! [`Turbine::from_toml_file`] loads any other turbine (see [`file`]).

pub mod file;

pub use file::TurbineError;

/// Maximum yaw rate of the actuator (docs/physics/turbine.md, "Yaw actuator"), degrees per second.
pub const MAX_YAW_RATE_DEG_PER_S: f64 = 0.5;

/// Width of the linear ramp that joins the idle state to the table at cut-in and cut-out, m/s.
pub const CUT_RAMP_MS: f64 = 1e-8;

/// Wind speed up to which an augmented table extends, m/s.
pub const TABLE_END_MS: f64 = 100.0;

/// One node of the rotor quadrature: position in rotor radii in the flow-frame (y, z) plane,
/// relative to the hub, and weight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorNode {
    /// Lateral offset ξ in rotor radii (flow-frame y).
    pub xi: f64,
    /// Vertical offset η in rotor radii (z).
    pub eta: f64,
    /// Quadrature weight (the weights sum to 1).
    pub weight: f64,
}

const SQRT_2_3: f64 = 0.816_496_580_927_726;
const SQRT_1_6: f64 = 0.408_248_290_463_863;
const SQRT_1_2: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The CGI-7 circular Gauss quadrature over the rotor disc (docs/physics/turbine.md,
/// "Rotor averaging (CGI-7)"): the hub with weight 1/4, `(±√(2/3), 0)` and `(±√(1/6), ±√(1/2))`
/// with weight 1/8 each. Not rotated with yaw.
pub const CGI7_NODES: [RotorNode; 7] = [
    RotorNode {
        xi: 0.0,
        eta: 0.0,
        weight: 0.25,
    },
    RotorNode {
        xi: SQRT_2_3,
        eta: 0.0,
        weight: 0.125,
    },
    RotorNode {
        xi: -SQRT_2_3,
        eta: 0.0,
        weight: 0.125,
    },
    RotorNode {
        xi: SQRT_1_6,
        eta: SQRT_1_2,
        weight: 0.125,
    },
    RotorNode {
        xi: SQRT_1_6,
        eta: -SQRT_1_2,
        weight: 0.125,
    },
    RotorNode {
        xi: -SQRT_1_6,
        eta: SQRT_1_2,
        weight: 0.125,
    },
    RotorNode {
        xi: -SQRT_1_6,
        eta: -SQRT_1_2,
        weight: 0.125,
    },
];

/// Axial induction factor from the thrust coefficient (Madsen et al. 2020 polynomial;
/// docs/physics/turbine.md, "Induction").
pub fn induction(ct: f64) -> f64 {
    ct * (0.2460 + ct * (0.0586 + ct * 0.0883))
}

/// One point of a turbine's power and thrust table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TablePoint {
    /// Wind speed, m/s.
    pub ws_ms: f64,
    /// Electrical power, W.
    pub power_w: f64,
    /// Thrust coefficient.
    pub ct: f64,
}

/// A wind turbine: geometry and its power/thrust table.
#[derive(Debug, Clone, PartialEq)]
pub struct Turbine {
    /// Human-readable name.
    pub name: String,
    /// Rotor diameter, m.
    pub diameter_m: f64,
    /// Hub height above ground, m.
    pub hub_height_m: f64,
    /// The augmented table, strictly increasing in wind speed.
    table: Vec<TablePoint>,
}

/// The DTU 10 MW table shipped with the crate (docs/physics/turbine.md, "Power and thrust tables").
const DTU10MW_CSV: &str = include_str!("../../../data/dtu10mw.csv");

impl Turbine {
    /// Builds a turbine from its table. The table is augmented with idle points (power 0,
    /// `ct_idle`) unless it already starts at 0 m/s and ends at [`TABLE_END_MS`]: see the module docs.
    pub fn new(
        name: &str,
        diameter_m: f64,
        hub_height_m: f64,
        ct_idle: f64,
        points: &[TablePoint],
    ) -> Result<Self, TurbineError> {
        file::validate(diameter_m, hub_height_m, ct_idle, points)?;
        let idle = |ws_ms| TablePoint {
            ws_ms,
            power_w: 0.0,
            ct: ct_idle,
        };
        let mut table = Vec::with_capacity(points.len() + 4);
        let first = points[0].ws_ms;
        if first > 0.0 {
            table.push(idle(0.0));
            if first - CUT_RAMP_MS > 0.0 {
                table.push(idle(first - CUT_RAMP_MS));
            }
        }
        table.extend_from_slice(points);
        let last = points[points.len() - 1].ws_ms;
        if last < TABLE_END_MS {
            table.push(idle(last + CUT_RAMP_MS));
            if last + CUT_RAMP_MS < TABLE_END_MS {
                table.push(idle(TABLE_END_MS));
            }
        }
        Ok(Self {
            name: name.to_string(),
            diameter_m,
            hub_height_m,
            table,
        })
    }

    /// The DTU 10 MW reference turbine (D = 178.3 m, H = 119 m) with the loss-corrected power column.
    pub fn dtu10mw() -> Self {
        let points = file::parse_table("dtu10mw.csv", DTU10MW_CSV)
            .expect("the shipped DTU 10 MW table is valid");
        Self::new("DTU 10 MW", 178.3, 119.0, 0.059, &points).expect("DTU 10 MW data are valid")
    }

    /// Rotor radius, m.
    pub fn radius_m(&self) -> f64 {
        0.5 * self.diameter_m
    }

    /// The augmented table the interpolation runs on.
    pub fn table(&self) -> &[TablePoint] {
        &self.table
    }

    /// Tabulated power and thrust coefficient at wind speed `u_ms`, interpolated linearly.
    pub fn power_ct(&self, u_ms: f64) -> (f64, f64) {
        let table = &self.table;
        let above = table.partition_point(|p| p.ws_ms <= u_ms);
        if above == 0 {
            return (table[0].power_w, table[0].ct);
        }
        if above == table.len() {
            let last = table[above - 1];
            return (last.power_w, last.ct);
        }
        let (lo, hi) = (table[above - 1], table[above]);
        let w = (u_ms - lo.ws_ms) / (hi.ws_ms - lo.ws_ms);
        (
            lo.power_w + w * (hi.power_w - lo.power_w),
            lo.ct + w * (hi.ct - lo.ct),
        )
    }

    /// Tabulated power at wind speed `u_ms`, W.
    pub fn power_w(&self, u_ms: f64) -> f64 {
        self.power_ct(u_ms).0
    }

    /// Tabulated thrust coefficient at wind speed `u_ms`.
    pub fn ct(&self, u_ms: f64) -> f64 {
        self.power_ct(u_ms).1
    }

    /// The yaw law: power (W) and thrust coefficient at rotor wind `u_ms` and misalignment `yaw_rad`,
    /// `(P_tab(u cos γ), Ct_tab(u cos γ) cos²γ)`.
    pub fn yawed_power_ct(&self, u_ms: f64, yaw_rad: f64) -> (f64, f64) {
        let cos_yaw = yaw_rad.cos();
        let (power_w, ct) = self.power_ct(u_ms * cos_yaw);
        (power_w, ct * cos_yaw * cos_yaw)
    }

    /// Largest tabulated power between 10 and 24 m/s, W: the `P_max` that scales power observations.
    pub fn max_power_w(&self) -> f64 {
        let (lo_ms, hi_ms) = (10.0, 24.0);
        self.table
            .iter()
            .filter(|p| p.ws_ms > lo_ms && p.ws_ms < hi_ms)
            .map(|p| p.power_w)
            .fold(self.power_w(lo_ms).max(self.power_w(hi_ms)), f64::max)
    }

    /// Speeds (m/s) between which the turbine produces power: the first and last table points
    /// with positive power.
    pub fn operating_range_ms(&self) -> (f64, f64) {
        let mut producing = self.table.iter().filter(|p| p.power_w > 0.0);
        let first = producing.next().map_or(0.0, |p| p.ws_ms);
        let last = producing.next_back().map_or(first, |p| p.ws_ms);
        (first, last)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_rel(actual: f64, expected: f64, tol: f64) {
        assert!(
            ((actual - expected) / expected).abs() <= tol,
            "{actual} vs {expected}"
        );
    }

    #[test]
    fn dtu10mw_reference_table_values() {
        let t = Turbine::dtu10mw();
        assert_eq!(t.diameter_m, 178.3);
        assert_eq!(t.hub_height_m, 119.0);
        assert_rel(t.power_w(10.0), 6_849_310.0, 1e-3);
        assert_rel(t.ct(10.0), 0.814, 1e-3);
        assert_rel(t.power_w(8.0), 3_506_860.0, 1e-3);
        assert_rel(t.power_w(15.0), 10_042_680.0, 1e-3);
        assert_eq!(t.power_w(26.0), 0.0);
        assert_rel(t.ct(26.0), 0.059, 1e-9);
        assert_rel(t.max_power_w(), 10_042_678.0, 1e-6);
    }

    #[test]
    fn yaw_law_reference_power_ratio_and_thrust() {
        let t = Turbine::dtu10mw();
        let (p0, _) = t.yawed_power_ct(8.0, 0.0);
        let (p20, ct20) = t.yawed_power_ct(8.0, 20f64.to_radians());
        assert_rel(p20 / p0, 0.8416, 1e-3);
        assert_rel(ct20, 0.7375, 1e-3);
        // Power depends on yaw only through cos γ.
        assert_eq!(t.yawed_power_ct(8.0, -0.3), t.yawed_power_ct(8.0, 0.3));
    }

    #[test]
    fn cut_in_and_cut_out_are_narrow_ramps() {
        let t = Turbine::dtu10mw();
        assert_eq!(t.power_w(3.9), 0.0);
        assert_rel(t.ct(3.9), 0.059, 1e-9);
        assert_rel(t.power_w(4.0), 263_388.0, 1e-9);
        assert_rel(t.power_w(25.0), 9_997_558.0, 1e-9);
        assert_eq!(t.power_w(25.1), 0.0);
        assert_eq!(t.power_w(0.0), 0.0);
        assert_eq!(t.power_w(150.0), 0.0);
        assert_eq!(t.operating_range_ms(), (4.0, 25.0));
    }

    #[test]
    fn operating_table_is_augmented_like_the_shipped_one() {
        let shipped = Turbine::dtu10mw();
        let operating: Vec<TablePoint> = shipped
            .table()
            .iter()
            .copied()
            .filter(|p| p.power_w > 0.0)
            .collect();
        let built = Turbine::new("DTU 10 MW", 178.3, 119.0, 0.059, &operating).unwrap();
        assert_eq!(built.table().len(), shipped.table().len());
        for (a, b) in built.table().iter().zip(shipped.table()) {
            assert!((a.ws_ms - b.ws_ms).abs() < 1e-12 && a.power_w == b.power_w && a.ct == b.ct);
        }
    }

    #[test]
    fn cgi7_weights_sum_to_one_and_integrate_r_squared() {
        let total: f64 = CGI7_NODES.iter().map(|n| n.weight).sum();
        assert!((total - 1.0).abs() < 1e-15);
        assert!((SQRT_2_3 - (2.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((SQRT_1_6 - (1.0f64 / 6.0).sqrt()).abs() < 1e-15);
        // The quadrature integrates r² over the unit disc exactly: mean of r² is 1/2.
        let r2: f64 = CGI7_NODES
            .iter()
            .map(|n| n.weight * (n.xi * n.xi + n.eta * n.eta))
            .sum();
        assert!((r2 - 0.5).abs() < 1e-15);
    }

    #[test]
    fn induction_polynomial() {
        assert!(
            (induction(0.814)
                - (0.2460 * 0.814 + 0.0586 * 0.814f64.powi(2) + 0.0883 * 0.814f64.powi(3)))
            .abs()
                < 1e-15
        );
        assert_eq!(induction(0.0), 0.0);
        assert_eq!(MAX_YAW_RATE_DEG_PER_S * 10.0, 5.0);
    }
}
