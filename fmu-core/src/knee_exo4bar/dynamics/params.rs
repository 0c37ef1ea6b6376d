//! The parameters of KneeExo4Bar ([`Params`]) with their defaults, the anthropometric ratios
//! they are built from ([`winter`]), and the knee flexion of the default standing posture.

use std::f64::consts::PI;

use super::ContactLaw;

/// Winter's anthropometric ratios (Biomechanics and Motor Control of Human Movement, 4th ed.,
/// Table 4.1): centre of mass from the proximal end and radius of gyration about the centre, as
/// fractions of the segment length.
pub mod winter {
    /// Thigh: centre of mass from the hip.
    pub const THIGH_COM: f64 = 0.433;
    /// Thigh: radius of gyration about the centre of mass.
    pub const THIGH_GYR: f64 = 0.323;
    /// Leg (shank): centre of mass from the knee.
    pub const SHANK_COM: f64 = 0.433;
    /// Leg (shank): radius of gyration about the centre of mass.
    pub const SHANK_GYR: f64 = 0.302;
    /// Foot: radius of gyration about the centre of mass (ankle to head of metatarsal II).
    pub const FOOT_GYR: f64 = 0.475;
    /// HAT (head, arms, trunk): centre of mass from the greater trochanter (hip).
    pub const HAT_COM: f64 = 0.626;
    /// HAT: radius of gyration about the centre of mass.
    pub const HAT_GYR: f64 = 0.496;
    /// Thigh length / body height.
    pub const THIGH_PER_HEIGHT: f64 = 0.245;
    /// Hip (greater trochanter) to shoulder (glenohumeral joint) / body height.
    pub const HAT_PER_HEIGHT: f64 = 0.288;
    /// Ankle height / body height.
    pub const ANKLE_PER_HEIGHT: f64 = 0.039;
}

/// The physical parameters of KneeExo4Bar with their defaults. SI units; angles in rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Gravitational acceleration in m/s², along −y.
    pub g: f64,
    /// Hip–knee length in m (seed Table 1); also the four-bar's frame link.
    pub l_thigh: f64,
    /// Knee–ankle length in m (seed Table 1).
    pub l_shank: f64,
    /// Human thigh mass in kg (seed Table 2).
    pub m_thigh: f64,
    /// Human shank mass in kg (seed Table 2).
    pub m_shank: f64,
    /// Human foot mass in kg (seed Table 2).
    pub m_foot: f64,
    /// Torso mass in kg (seed Table 2: head, arms, trunk and the contralateral leg).
    pub m_torso: f64,
    /// Thigh centre of mass from the hip along the thigh, m.
    pub s_thigh: f64,
    /// Shank centre of mass from the knee along the shank, m.
    pub s_shank: f64,
    /// Torso centre of mass above the hip along the torso axis, m.
    pub s_torso: f64,
    /// Thigh inertia about its centre of mass, kg·m².
    pub i_thigh: f64,
    /// Shank inertia about its centre of mass, kg·m².
    pub i_shank: f64,
    /// Foot inertia about its centre of mass, kg·m².
    pub i_foot: f64,
    /// Torso inertia about its centre of mass, kg·m².
    pub i_torso: f64,
    /// Hip to shoulder along the torso axis, m (drawing only).
    pub l_torso: f64,
    /// Ankle height above the sole, m.
    pub foot_height: f64,
    /// Heel contact point behind the ankle, m.
    pub foot_heel: f64,
    /// Toe contact point (metatarsal heads) ahead of the ankle, m.
    pub foot_toe: f64,
    /// Foot centre of mass ahead of the ankle, m (foot frame).
    pub foot_com_x: f64,
    /// Foot centre of mass from the ankle along the foot's up axis, m (negative: below the
    /// ankle).
    pub foot_com_y: f64,
    /// Dorsiflexion of the locked ankle, rad: the foot frame is the shank frame turned by this
    /// angle counter-clockwise (0: sole perpendicular to the shank).
    pub ankle_angle: f64,
    /// Hip to the sole of the contralateral (healthy) foot along the torso axis, m: a contact
    /// point of the torso body.
    pub l_contra: f64,
    /// Crank length a, m.
    pub l_crank: f64,
    /// Coupler length b, m.
    pub l_coupler: f64,
    /// Rocker length c, m.
    pub l_rocker: f64,
    /// Assembly branch of the four-bar, +1 or −1.
    pub branch: f64,
    /// Knee flexion at the linkage's extension limit (largest rocker angle), rad.
    pub knee_at_limit: f64,
    /// Crank mass in kg (uniform bar).
    pub m_crank: f64,
    /// Coupler mass in kg (uniform bar).
    pub m_coupler: f64,
    /// Rocker mass in kg (uniform bar, fixed to the shank).
    pub m_rocker: f64,
    /// Exoskeleton thigh bar (four-bar frame, hip to knee) mass in kg (uniform bar).
    pub m_exo_thigh: f64,
    /// Exoskeleton shank bar (knee to ankle) mass in kg (uniform bar).
    pub m_exo_shank: f64,
    /// Motor rotor and gearbox inertia reflected to the crank axis, kg·m²: it turns with the
    /// crank relative to the hip belt (kinetic energy ½ I (ω_crank − ω_torso)²).
    pub i_motor: f64,
    /// Balance spring anchor on the hip belt, above the hip along the torso axis, m (seed's a).
    pub spring_a: f64,
    /// Balance spring anchor on the thigh, from the hip along the thigh, m (seed's r).
    pub spring_r: f64,
    /// Free length l0 of the balance spring, m (0: the zero-free-length spring of the seed's
    /// eq. 8).
    pub spring_free_length: f64,
    /// Tension of the balance spring at its free length, N (F0 ≥ 0): the tension is
    /// F0 + k (L − l0) at anchor distance L, and zero where that is negative (the spring goes
    /// slack).
    pub spring_preload: f64,
    /// Turn of the hip-belt anchor about the hip from the torso axis, rad (counter-clockwise;
    /// negative moves it forward of the torso): the spring then pulls the thigh towards the
    /// direction hip_angle = π + spring_anchor_angle and biases the hip.
    pub spring_anchor_angle: f64,
    /// Compensation fraction f (1): with `spring_auto`, k = f m g s / (a r).
    pub spring_fraction: f64,
    /// Size the spring by the seed's eq. 8 (true) or take `k_spring` as given (false).
    pub spring_auto: bool,
    /// Spring stiffness in N/m used when `spring_auto` is false.
    pub k_spring: f64,
    /// Viscous damping of the hip (torso–thigh), N·m·s/rad.
    pub d_hip: f64,
    /// Viscous damping of the knee (thigh–shank), N·m·s/rad.
    pub d_knee: f64,
    /// Foot–floor contact law (also for the contralateral foot).
    pub contact: ContactLaw,
    /// Extension of the contralateral leg during the weight shift, m: the healthy leg takes the
    /// body's weight so that the exoskeleton leg can swing (0: no weight shift).
    pub contra_extension: f64,
    /// Start of the weight shift onto the contralateral leg, s.
    pub shift_time: f64,
    /// Start of the weight return onto the exoskeleton leg, s.
    pub return_time: f64,
    /// Duration of each of the two transfers (an Adams STEP), s.
    pub shift_duration: f64,
}

impl Default for Params {
    fn default() -> Self {
        use winter::*;
        let l_thigh = 0.4008;
        let l_shank = 0.3959;
        let (m_thigh, m_shank, m_foot, m_torso) = (7.41, 3.49, 1.09, 63.01);
        let height = l_thigh / THIGH_PER_HEIGHT;
        let foot_height = ANKLE_PER_HEIGHT * height;
        let (foot_com_x, foot_com_y) = (0.06, -0.03);
        let foot_segment = (0.15f64.powi(2) + foot_height.powi(2)).sqrt();
        let i_thigh = m_thigh * (THIGH_GYR * l_thigh).powi(2);
        let i_shank = m_shank * (SHANK_GYR * l_shank).powi(2);
        let i_foot = m_foot * (FOOT_GYR * foot_segment).powi(2);
        let s_thigh = THIGH_COM * l_thigh;
        let s_shank = SHANK_COM * l_shank;
        // Torso = HAT + the contralateral leg hanging straight under the hip (seed Table 2 lumps
        // it into the torso: 84.02 % = 100 % − thigh − shank − foot).
        let l_hat = HAT_PER_HEIGHT * height;
        let m_leg = m_thigh + m_shank + m_foot;
        let m_hat = m_torso - m_leg;
        let y_hat = HAT_COM * l_hat;
        let i_hat = m_hat * (HAT_GYR * l_hat).powi(2);
        let parts = [
            (m_thigh, -s_thigh, i_thigh),
            (m_shank, -(l_thigh + s_shank), i_shank),
            (m_foot, -(l_thigh + l_shank - foot_com_y), i_foot),
        ];
        let y_leg = parts.iter().map(|p| p.0 * p.1).sum::<f64>() / m_leg;
        let i_leg: f64 = parts
            .iter()
            .map(|p| p.2 + p.0 * (p.1 - y_leg).powi(2))
            .sum();
        let s_torso = (m_hat * y_hat + m_leg * y_leg) / m_torso;
        let i_torso =
            i_hat + m_hat * (y_hat - s_torso).powi(2) + i_leg + m_leg * (y_leg - s_torso).powi(2);
        Params {
            g: 9.81,
            l_thigh,
            l_shank,
            m_thigh,
            m_shank,
            m_foot,
            m_torso,
            s_thigh,
            s_shank,
            s_torso,
            i_thigh,
            i_shank,
            i_foot,
            i_torso,
            l_torso: l_hat,
            foot_height,
            foot_heel: 0.05,
            foot_toe: 0.15,
            foot_com_x,
            foot_com_y,
            ankle_angle: DEFAULT_KNEE_STANDING / 2.0,
            l_contra: 0.851,
            l_crank: 0.06,
            l_coupler: 0.40,
            l_rocker: 0.10,
            branch: 1.0,
            knee_at_limit: 0.0,
            m_crank: 0.15,
            m_coupler: 0.25,
            m_rocker: 0.10,
            m_exo_thigh: 0.60,
            m_exo_shank: 0.40,
            i_motor: 0.01,
            spring_a: 0.10,
            spring_r: 0.20,
            spring_free_length: 0.0,
            spring_preload: 0.0,
            spring_anchor_angle: 0.0,
            spring_fraction: 0.5,
            spring_auto: true,
            k_spring: 0.0,
            d_hip: 0.0,
            d_knee: 0.0,
            contact: ContactLaw {
                stiffness: 1.0e5,
                exponent: 1.5,
                damping: 2000.0,
                depth: 0.002,
                mu_static: 0.6,
                mu_dynamic: 0.5,
                v_stiction: 0.01,
                v_friction: 0.1,
            },
            contra_extension: 0.0,
            shift_time: 0.25,
            return_time: 1.25,
            shift_duration: 0.2,
        }
    }
}

/// Knee flexion of the default standing posture, rad (5°).
pub const DEFAULT_KNEE_STANDING: f64 = 5.0 * PI / 180.0;
