//! [`evaluate`]: a pure function from a [`ServoConfig`] to a serialisable [`ServoEvaluation`]
//! holding everything the paper's servo figures and tables need.

use super::loops::{DsaLoop, SasLoop, IN_D, IN_V, OUT_E, OUT_YM};
use super::margins::{margins, LoopMargins};
use super::models::{self, check_positive, Eq11Form};
use super::spectrum::{CarriageMode, PsdTable, SpectrumLevel, VibrationSpectra};
use super::tf::{bode, log_grid_hz, peak_magnitude, Tf};
use super::ServoError;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How the first-mode damping ratio varies when f1 is swept (Figs. 6-8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DampingScaling {
    /// `zeta1` is the same for every f1 (Table 1 gives 0.5; the paper varies only f1).
    #[default]
    ConstantRatio,
    /// Added stiffness with the damping coefficient of the f1 = `f1_reference_hz` carriage:
    /// `zeta1(f1) = zeta1 * f1_reference / f1`.
    ConstantCoefficient,
}

/// Reference plant of the 120 Hz RRO current ratio ("typical VCM servo").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CurrentReference {
    /// Freely rotating carriage: `P_v` with the first mode replaced by `K_p / s^2`.
    #[default]
    RigidBody,
    /// The benchmark plant `P_v` with the conventional loop's first mode (f1 = 90 Hz).
    DsaPlant,
}

/// First mode of the carriage: frequency (Hz) and damping ratio.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FirstMode {
    /// First-mode frequency, Hz.
    pub f1_hz: f64,
    /// First-mode damping ratio.
    pub zeta: f64,
}

/// Everything [`evaluate`] needs. `Default` is the paper's setting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ServoConfig {
    /// First-mode frequencies (Hz) of the dual-stage sweep (Figs. 7, 8; one `dsa` entry each).
    pub f1_sweep_hz: Vec<f64>,
    /// f1 values (Hz) of the Bode families (Figs. 3, 5, 6).
    pub bode_f1_hz: Vec<f64>,
    /// Normalisation f1 of Figs. 7, 8 (Hz); also the first mode's damping reference.
    pub f1_reference_hz: f64,
    /// Carriage first mode in the conventional dual-stage loop (Table 1: 90 Hz, 0.5).
    pub dsa_mode: FirstMode,
    /// Carriage first mode with the stiffness actuator engaged (SAS; 930 Hz, Fig. 15).
    pub sas_mode: FirstMode,
    /// How `zeta1` changes with f1 in the sweep.
    pub damping_scaling: DampingScaling,
    /// Gain `K` of Eq. 1 (not printed; `K = B_m = 1` reproduces the printed margins).
    pub k_estimator: f64,
    /// Which reading of the SAS controller of Eq. 11 is used.
    pub eq11: Eq11Form,
    /// RRO frequency of Fig. 8 and the current ratio (Hz; 120 Hz at 7200 rpm).
    pub rro_frequency_hz: f64,
    /// Reference plant of the 120 Hz RRO current ratio.
    pub current_reference: CurrentReference,
    /// Carriage-vibration spectra for Tables 5, 6.
    pub vibration: VibrationSpectra,
    /// Damping ratios of the damping-sensitivity table (free and engaged carriage modes).
    pub damping_study: Vec<f64>,
    /// Bode data grid: from, to (Hz) and points per decade.
    pub bode_grid_hz: [f64; 2],
    /// Bode grid points per decade.
    pub bode_points_per_decade: usize,
    /// Margin scan grid: from, to (Hz) and points per decade (crossings refined in between).
    pub margin_grid_hz: [f64; 2],
    /// Margin scan points per decade.
    pub margin_points_per_decade: usize,
}

impl Default for ServoConfig {
    fn default() -> Self {
        ServoConfig {
            f1_sweep_hz: (0..=91).map(|i| 90.0 + 10.0 * i as f64).collect(),
            bode_f1_hz: vec![90.0, 210.0, 330.0, 450.0],
            f1_reference_hz: 90.0,
            dsa_mode: FirstMode {
                f1_hz: 90.0,
                zeta: 0.5,
            },
            sas_mode: FirstMode {
                f1_hz: 930.0,
                zeta: 0.05,
            },
            damping_scaling: DampingScaling::ConstantRatio,
            k_estimator: 1.0,
            eq11: Eq11Form::Corrected,
            rro_frequency_hz: 120.0,
            current_reference: CurrentReference::RigidBody,
            vibration: VibrationSpectra::default(),
            damping_study: vec![0.01, 0.02, 0.05, 0.1, 0.2],
            bode_grid_hz: [10.0, 5.0e4],
            bode_points_per_decade: 200,
            margin_grid_hz: [1.0, 1.0e5],
            margin_points_per_decade: 2000,
        }
    }
}

/// One Bode curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodeData {
    /// Legend label.
    pub name: String,
    /// Frequencies, Hz.
    pub frequency_hz: Vec<f64>,
    /// Magnitude, dB.
    pub magnitude_db: Vec<f64>,
    /// Phase, deg (unwrapped).
    pub phase_deg: Vec<f64>,
}

/// One point of the dual-stage sweep over f1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DsaPoint {
    /// First-mode frequency of the carriage, Hz.
    pub f1_hz: f64,
    /// First-mode damping ratio.
    pub zeta1: f64,
    /// True when every closed-loop pole has a negative real part.
    pub closed_loop_stable: bool,
    /// Smallest upper gain margin, dB (`None`: no phase crossover).
    pub gain_margin_db: Option<f64>,
    /// Smallest phase margin over the gain crossovers, deg (`None`: no crossover).
    pub phase_margin_deg: Option<f64>,
    /// Frequency of that gain crossover, Hz.
    pub gain_crossover_hz: Option<f64>,
    /// Frequency of that phase crossover, Hz.
    pub phase_crossover_hz: Option<f64>,
    /// RMS of y_m for white d of unit two-sided spectral density, m (Fig. 7 before normalising).
    pub ym_rms_white_d: f64,
    /// `ym_rms_white_d` over its value at `f1_reference_hz` (Fig. 7).
    pub ym_rms_normalized: f64,
    /// Peak of `|y_m/d|` over the margin grid (m per unit acceleration), and its frequency (Hz).
    pub ym_peak_gain: f64,
    /// Frequency of that peak, Hz.
    pub ym_peak_hz: f64,
    /// `ym_peak_gain` over its value at `f1_reference_hz`: an alternative reading of Fig. 7
    /// (see `validation/servo.md`, section 3.4).
    pub ym_peak_normalized: f64,
    /// `1 / |P_v(j 2 pi f_RRO)|` (Fig. 8 before normalising), (rad/s)^-2 units of `K_p`.
    pub stiffness_120hz: f64,
    /// `stiffness_120hz` over its value at `f1_reference_hz` (Fig. 8).
    pub stiffness_120hz_normalized: f64,
    /// All crossings, the headline margins and the closed-loop poles.
    pub margins: LoopMargins,
}

/// NRPE and secondary-actuator stroke (3 sigma) of both systems, and reduction ratios.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseTable {
    /// Damping ratio of the free carriage mode (model spectra only).
    pub zeta_free: Option<f64>,
    /// Damping ratio of the engaged carriage mode (model spectra only).
    pub zeta_engaged: Option<f64>,
    /// One-sided white acceleration PSD used, (m/s^2)^2/Hz (model spectra only).
    pub acceleration_psd: Option<f64>,
    /// Dual-stage NRPE, 3 sigma, m.
    pub nrpe_3sigma_dsa_m: f64,
    /// SAS NRPE, 3 sigma, m.
    pub nrpe_3sigma_sas_m: f64,
    /// `1 - SAS / DSA`, percent (Table 5).
    pub nrpe_reduction_percent: f64,
    /// Dual-stage secondary-actuator stroke, 3 sigma, m.
    pub stroke_3sigma_dsa_m: f64,
    /// SAS secondary-actuator stroke, 3 sigma, m.
    pub stroke_3sigma_sas_m: f64,
    /// `1 - SAS / DSA`, percent (Table 6).
    pub stroke_reduction_percent: f64,
}

/// `Vec<(String, f64)>` as `[{"variant": name, "ratio": value}, ...]` (JSON objects with
/// names, not tuples), both ways.
mod variants_as_objects {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Variant {
        variant: String,
        ratio: f64,
    }

    pub fn serialize<S: Serializer>(v: &[(String, f64)], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|(n, r)| Variant {
            variant: n.clone(),
            ratio: *r,
        }))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<(String, f64)>, D::Error> {
        Ok(Vec::<Variant>::deserialize(d)?
            .into_iter()
            .map(|v| (v.variant, v.ratio))
            .collect())
    }
}

/// SAS results (Figs. 17, 18, the 120 Hz current ratio).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SasResult {
    /// True when every closed-loop pole has a negative real part.
    pub closed_loop_stable: bool,
    /// Smallest upper gain margin, dB (`None`: no phase crossover).
    pub gain_margin_db: Option<f64>,
    /// Smallest phase margin over the gain crossovers, deg (`None`: no crossover).
    pub phase_margin_deg: Option<f64>,
    /// Frequency of that gain crossover, Hz.
    pub gain_crossover_hz: Option<f64>,
    /// Frequency of that phase crossover, Hz.
    pub phase_crossover_hz: Option<f64>,
    /// `|1/P_v,engaged| / |1/P_v,reference|` at `rro_frequency_hz` (the paper: 60).
    pub rro_current_ratio: f64,
    /// The ratio for every reference/plant variant, for the record (`validation/servo.md`);
    /// in JSON one object per variant, `{"variant": "...", "ratio": 184.5}`.
    #[serde(with = "variants_as_objects")]
    pub rro_current_ratio_variants: Vec<(String, f64)>,
    /// All crossings, the headline margins and the closed-loop poles.
    pub margins: LoopMargins,
}

/// Everything a report needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ServoEvaluation {
    /// The configuration evaluated.
    pub config: ServoConfig,
    /// Conventional loop (f1 = `dsa_mode`), margins and all crossings.
    pub dsa_nominal: DsaPoint,
    /// The dual-stage sweep, one point per `f1_sweep_hz` (Figs. 7, 8).
    pub dsa: Vec<DsaPoint>,
    /// The SAS loop.
    pub sas: SasResult,
    /// Fig. 3 (one curve per `bode_f1_hz`), Fig. 4, Fig. 5, Fig. 6, Fig. 17, Fig. 18.
    pub fig3_pv: Vec<BodeData>,
    /// Fig. 4: the secondary actuator P_m.
    pub fig4_pm: BodeData,
    /// Fig. 5: dual-stage loop gain L per f1.
    pub fig5_dsa_open_loop: Vec<BodeData>,
    /// Fig. 6: y_m / d per f1.
    pub fig6_ym_over_d: Vec<BodeData>,
    /// Fig. 17: SAS loop gain.
    pub fig17_sas_open_loop: BodeData,
    /// Fig. 18: sensitivity of the dual-stage and SAS loops.
    pub fig18_sensitivity: Vec<BodeData>,
    /// Position-error and stroke PSDs (Figs. 19, 20 analogues, default spectra), m^2/Hz.
    pub psd_frequency_hz: Vec<f64>,
    /// Dual-stage NRPE PSD, m^2/Hz.
    pub psd_nrpe_dsa: Vec<f64>,
    /// SAS NRPE PSD, m^2/Hz.
    pub psd_nrpe_sas: Vec<f64>,
    /// Dual-stage stroke PSD, m^2/Hz.
    pub psd_stroke_dsa: Vec<f64>,
    /// SAS stroke PSD, m^2/Hz.
    pub psd_stroke_sas: Vec<f64>,
    /// Tables 5, 6 with the configured spectra.
    pub noise: NoiseTable,
    /// Dependence of Tables 5, 6 on the assumed carriage-mode damping (model spectra).
    pub damping_sensitivity: Vec<NoiseTable>,
}

fn w(f_hz: f64) -> f64 {
    2.0 * PI * f_hz
}

fn bode_of(name: &str, grid: &[f64], g: impl Fn(f64) -> Complex64) -> BodeData {
    let v: Vec<Complex64> = grid.iter().map(|&f| g(w(f))).collect();
    let (magnitude_db, phase_deg) = bode(&v);
    BodeData {
        name: name.into(),
        frequency_hz: grid.to_vec(),
        magnitude_db,
        phase_deg,
    }
}

fn validate(cfg: &ServoConfig) -> Result<(), ServoError> {
    for &f in cfg.f1_sweep_hz.iter().chain(&cfg.bode_f1_hz) {
        check_positive("f1_hz", f)?;
    }
    if cfg.f1_sweep_hz.is_empty() {
        return Err(ServoError::EmptySweep);
    }
    check_positive("f1_reference_hz", cfg.f1_reference_hz)?;
    check_positive("dsa_mode.f1_hz", cfg.dsa_mode.f1_hz)?;
    check_positive("sas_mode.f1_hz", cfg.sas_mode.f1_hz)?;
    check_positive("dsa_mode.zeta", cfg.dsa_mode.zeta)?;
    check_positive("sas_mode.zeta", cfg.sas_mode.zeta)?;
    check_positive("rro_frequency_hz", cfg.rro_frequency_hz)?;
    for &z in &cfg.damping_study {
        check_positive("damping_study", z)?;
    }
    for (name, [lo, hi], n) in [
        ("bode_grid_hz", cfg.bode_grid_hz, cfg.bode_points_per_decade),
        (
            "margin_grid_hz",
            cfg.margin_grid_hz,
            cfg.margin_points_per_decade,
        ),
    ] {
        check_positive(name, lo)?;
        if !(hi.is_finite() && hi > lo && (10..=100_000).contains(&n)) {
            return Err(ServoError::Grid {
                name: name.into(),
                lo_hz: lo,
                hi_hz: hi,
                points_per_decade: n,
            });
        }
    }
    if !cfg.k_estimator.is_finite() {
        return Err(ServoError::InvalidParameter {
            name: "k_estimator".into(),
            value: cfg.k_estimator,
            problem: "must be finite".into(),
        });
    }
    match &cfg.vibration {
        VibrationSpectra::Model {
            free,
            engaged,
            level,
        } => {
            check_positive("vibration free f_hz", free.f_hz)?;
            check_positive("vibration free zeta", free.zeta)?;
            check_positive("vibration engaged f_hz", engaged.f_hz)?;
            check_positive("vibration engaged zeta", engaged.zeta)?;
            let v = match level {
                SpectrumLevel::AccelerationPsd(v) | SpectrumLevel::CalibrateDsaNrpe3Sigma(v) => *v,
            };
            check_positive("vibration level", v)?;
        }
        VibrationSpectra::Tables { free, engaged } => {
            free.validate("free-carriage spectrum")?;
            engaged.validate("engaged-carriage spectrum")?;
        }
    }
    Ok(())
}

/// The first-mode damping ratio at f1 under `cfg.damping_scaling`.
fn zeta_at(cfg: &ServoConfig, f1: f64) -> f64 {
    match cfg.damping_scaling {
        DampingScaling::ConstantRatio => cfg.dsa_mode.zeta,
        DampingScaling::ConstantCoefficient => cfg.dsa_mode.zeta * cfg.f1_reference_hz / f1,
    }
}

/// The dual-stage sweep over `cfg.f1_sweep_hz` (Figs. 7, 8), normalised by the point at
/// `cfg.f1_reference_hz`.
fn dsa_sweep(cfg: &ServoConfig, mgrid: &[f64]) -> Result<Vec<DsaPoint>, ServoError> {
    let reference = dsa_point(
        cfg,
        cfg.f1_reference_hz,
        zeta_at(cfg, cfg.f1_reference_hz),
        mgrid,
    )?;
    let mut dsa = Vec::with_capacity(cfg.f1_sweep_hz.len());
    for &f1 in &cfg.f1_sweep_hz {
        let mut p = dsa_point(cfg, f1, zeta_at(cfg, f1), mgrid)?;
        p.ym_rms_normalized = p.ym_rms_white_d / reference.ym_rms_white_d;
        p.ym_peak_normalized = p.ym_peak_gain / reference.ym_peak_gain;
        p.stiffness_120hz_normalized = p.stiffness_120hz / reference.stiffness_120hz;
        dsa.push(p);
    }
    Ok(dsa)
}

/// The SAS loop's margins (refused when the closed loop is unstable) and its 120 Hz RRO
/// current ratio, with the ratio under every reference plant.
fn sas_result(
    cfg: &ServoConfig,
    nominal: &DsaLoop,
    sas_loop: &SasLoop,
    mgrid: &[f64],
) -> Result<SasResult, ServoError> {
    let sas_m = margins(&|om| sas_loop.open_loop(om), mgrid);
    let sas_poles = sas_loop.closed_loop(None)?.poles()?;
    let sas_lm = LoopMargins::new(sas_m, &sas_poles);
    if !sas_lm.closed_loop_stable {
        let worst = sas_poles
            .iter()
            .max_by(|a, b| a.re.total_cmp(&b.re))
            .copied()
            .unwrap_or_default();
        return Err(ServoError::Unstable {
            what: format!("SAS loop (Eq. 11 {:?})", cfg.eq11),
            pole_re: worst.re,
            pole_im: worst.im,
        });
    }
    let w_rro = w(cfg.rro_frequency_hz);
    let engaged = models::p_v(cfg.sas_mode.f1_hz, cfg.sas_mode.zeta, models::K_P)?;
    let engaged_single = carriage_single_mode(cfg.sas_mode)?;
    let stiff_engaged = 1.0 / engaged.at(w_rro).norm();
    let stiff_rigid = 1.0 / models::p_v_rigid_value(w_rro, models::K_P).norm();
    let stiff_dsa = 1.0 / nominal.p_v.at(w_rro).norm();
    let stiff_single = 1.0 / engaged_single.at(w_rro).norm();
    let stiff_single_rigid = w_rro * w_rro / models::K_P;
    let variants = vec![
        (
            "full P_v(engaged) / rigid-body P_v".to_string(),
            stiff_engaged / stiff_rigid,
        ),
        (
            "full P_v(engaged) / P_v(f1 = dsa_mode)".to_string(),
            stiff_engaged / stiff_dsa,
        ),
        (
            "single engaged mode / K_p/s^2".to_string(),
            stiff_single / stiff_single_rigid,
        ),
        (
            "(f_engaged / f_RRO)^2".to_string(),
            (cfg.sas_mode.f1_hz / cfg.rro_frequency_hz).powi(2),
        ),
    ];
    let rro_current_ratio = match cfg.current_reference {
        CurrentReference::RigidBody => stiff_engaged / stiff_rigid,
        CurrentReference::DsaPlant => stiff_engaged / stiff_dsa,
    };
    Ok(SasResult {
        closed_loop_stable: sas_lm.closed_loop_stable,
        gain_margin_db: sas_lm.margins.gain_margin_db,
        phase_margin_deg: sas_lm.margins.phase_margin_deg,
        gain_crossover_hz: sas_lm.margins.gain_crossover_hz,
        phase_crossover_hz: sas_lm.margins.phase_crossover_hz,
        rro_current_ratio,
        rro_current_ratio_variants: variants,
        margins: sas_lm,
    })
}

/// The Bode families of Figs. 3, 5, 6 (one curve per `cfg.bode_f1_hz`).
struct BodeFamilies {
    fig3_pv: Vec<BodeData>,
    fig5: Vec<BodeData>,
    fig6: Vec<BodeData>,
}

fn bode_families(cfg: &ServoConfig, bgrid: &[f64]) -> Result<BodeFamilies, ServoError> {
    let mut b = BodeFamilies {
        fig3_pv: Vec::new(),
        fig5: Vec::new(),
        fig6: Vec::new(),
    };
    for &f1 in &cfg.bode_f1_hz {
        let l = DsaLoop::paper(f1, zeta_at(cfg, f1), cfg.k_estimator)?;
        let name = format!("f1 = {f1} Hz");
        b.fig3_pv.push(bode_of(&name, bgrid, |om| l.p_v.at(om)));
        b.fig5.push(bode_of(&name, bgrid, |om| l.open_loop(om)));
        b.fig6.push(bode_of(&name, bgrid, |om| l.ym_over_d(om)));
    }
    Ok(b)
}

/// Tables 5 and 6 for every pair (free, engaged) of `cfg.damping_study` damping ratios (model
/// spectra only; empty with tabulated spectra).
fn damping_study(
    cfg: &ServoConfig,
    nominal: &DsaLoop,
    sas_loop: &SasLoop,
) -> Result<Vec<NoiseTable>, ServoError> {
    let mut out = Vec::new();
    if let VibrationSpectra::Model {
        free,
        engaged,
        level,
    } = &cfg.vibration
    {
        for &zf in &cfg.damping_study {
            for &ze in &cfg.damping_study {
                let v = VibrationSpectra::Model {
                    free: CarriageMode { zeta: zf, ..*free },
                    engaged: CarriageMode {
                        zeta: ze,
                        ..*engaged
                    },
                    level: *level,
                };
                out.push(noise_table(nominal, sas_loop, &v)?);
            }
        }
    }
    Ok(out)
}

/// Evaluates the paper's servo study for `cfg`.
pub fn evaluate(cfg: &ServoConfig) -> Result<ServoEvaluation, ServoError> {
    validate(cfg)?;
    let mgrid = log_grid_hz(
        cfg.margin_grid_hz[0],
        cfg.margin_grid_hz[1],
        cfg.margin_points_per_decade,
    );
    let bgrid = log_grid_hz(
        cfg.bode_grid_hz[0],
        cfg.bode_grid_hz[1],
        cfg.bode_points_per_decade,
    );
    let dsa = dsa_sweep(cfg, &mgrid)?;
    let dsa_nominal = dsa_point(cfg, cfg.dsa_mode.f1_hz, cfg.dsa_mode.zeta, &mgrid)?;
    let nominal = DsaLoop::paper(cfg.dsa_mode.f1_hz, cfg.dsa_mode.zeta, cfg.k_estimator)?;
    let sas_loop = SasLoop::paper(cfg.eq11);
    let sas = sas_result(cfg, &nominal, &sas_loop, &mgrid)?;
    let bodes = bode_families(cfg, &bgrid)?;
    let fig4_pm = bode_of("P_m", &bgrid, |om| models::p_m().at(om));
    let fig17 = bode_of("SAS open loop", &bgrid, |om| sas_loop.open_loop(om));
    let fig18 = vec![
        bode_of("dual-stage", &bgrid, |om| nominal.sensitivity(om)),
        bode_of("SAS", &bgrid, |om| sas_loop.sensitivity(om)),
    ];
    // Tables 5, 6 and the damping study.
    let noise = noise_table(&nominal, &sas_loop, &cfg.vibration)?;
    let damping_sensitivity = damping_study(cfg, &nominal, &sas_loop)?;
    let (psd_f, psd) = psd_curves(cfg, &nominal, &sas_loop, &noise, &bgrid)?;
    Ok(ServoEvaluation {
        config: cfg.clone(),
        dsa_nominal,
        dsa,
        sas,
        fig3_pv: bodes.fig3_pv,
        fig4_pm,
        fig5_dsa_open_loop: bodes.fig5,
        fig6_ym_over_d: bodes.fig6,
        fig17_sas_open_loop: fig17,
        fig18_sensitivity: fig18,
        psd_frequency_hz: psd_f,
        psd_nrpe_dsa: psd[0].clone(),
        psd_nrpe_sas: psd[1].clone(),
        psd_stroke_dsa: psd[2].clone(),
        psd_stroke_sas: psd[3].clone(),
        noise,
        damping_sensitivity,
    })
}

fn carriage_single_mode(m: FirstMode) -> Result<Tf, ServoError> {
    Ok(Tf::Modal {
        modes: vec![super::tf::ModeTerm {
            omega: w(m.f1_hz),
            zeta: m.zeta,
            residue: models::K_P,
        }],
    })
}

fn dsa_point(
    cfg: &ServoConfig,
    f1: f64,
    zeta1: f64,
    mgrid: &[f64],
) -> Result<DsaPoint, ServoError> {
    let l = DsaLoop::paper(f1, zeta1, cfg.k_estimator)?;
    let m = margins(&|om| l.open_loop(om), mgrid);
    let cl = l.closed_loop(None)?;
    let poles = cl.poles()?;
    let lm = LoopMargins::new(m, &poles);
    if !lm.closed_loop_stable {
        // Refuse: no stroke, no margins for an unstable loop. Report its worst pole.
        let worst = poles
            .iter()
            .max_by(|a, b| a.re.total_cmp(&b.re))
            .copied()
            .unwrap_or_default();
        return Err(ServoError::Unstable {
            what: format!("dual-stage loop at f1 = {f1} Hz (K = {})", cfg.k_estimator),
            pole_re: worst.re,
            pole_im: worst.im,
        });
    }
    let ym_rms = cl.h2_norm_squared(OUT_YM, IN_D)?.sqrt();
    let (ym_peak_hz, ym_peak_gain) = peak_magnitude(&|om| l.ym_over_d(om), mgrid)
        .ok_or_else(|| ServoError::Numerical(format!("|y_m/d| not finite at f1 = {f1} Hz")))?;
    let stiff = 1.0 / l.p_v.at(w(cfg.rro_frequency_hz)).norm();
    Ok(DsaPoint {
        f1_hz: f1,
        zeta1,
        closed_loop_stable: lm.closed_loop_stable,
        gain_margin_db: lm.margins.gain_margin_db,
        phase_margin_deg: lm.margins.phase_margin_deg,
        gain_crossover_hz: lm.margins.gain_crossover_hz,
        phase_crossover_hz: lm.margins.phase_crossover_hz,
        ym_rms_white_d: ym_rms,
        ym_rms_normalized: 1.0,
        ym_peak_gain,
        ym_peak_hz,
        ym_peak_normalized: 1.0,
        stiffness_120hz: stiff,
        stiffness_120hz_normalized: 1.0,
        margins: lm,
    })
}

/// Variances per unit one-sided acceleration PSD of (NRPE, stroke) for a loop's closed-loop
/// system with the vibration model appended: `S0/2 ||G||^2` with `S0 = 1`.
fn model_variances(cl: &super::ss::StateSpace) -> Result<(f64, f64), ServoError> {
    Ok((
        0.5 * cl.h2_norm_squared(OUT_E, IN_V)?,
        0.5 * cl.h2_norm_squared(OUT_YM, IN_V)?,
    ))
}

fn noise_table(
    dsa: &DsaLoop,
    sas: &SasLoop,
    spectra: &VibrationSpectra,
) -> Result<NoiseTable, ServoError> {
    let (nd, sd, ns, ss, zf, ze, psd) = match spectra {
        VibrationSpectra::Model {
            free,
            engaged,
            level,
        } => {
            let (nd, sd) = model_variances(&dsa.closed_loop(Some(&free.tf()?))?)?;
            let (ns, ss) = model_variances(&sas.closed_loop(Some(&engaged.tf()?))?)?;
            let s0 = match level {
                SpectrumLevel::AccelerationPsd(v) => *v,
                SpectrumLevel::CalibrateDsaNrpe3Sigma(target) => (target / 3.0).powi(2) / nd,
            };
            (
                nd * s0,
                sd * s0,
                ns * s0,
                ss * s0,
                Some(free.zeta),
                Some(engaged.zeta),
                Some(s0),
            )
        }
        VibrationSpectra::Tables { free, engaged } => {
            let nd = free.variance_through(&|f| dsa.sensitivity(w(f)).norm_sqr());
            let sd = free.variance_through(&|f| dsa.ym_over_v(w(f)).norm_sqr());
            let ns = engaged.variance_through(&|f| sas.sensitivity(w(f)).norm_sqr());
            let ss = engaged.variance_through(&|f| sas.ym_over_v(w(f)).norm_sqr());
            (nd, sd, ns, ss, None, None, None)
        }
    };
    let three = |v: f64| 3.0 * v.sqrt();
    let red = |a: f64, b: f64| 100.0 * (1.0 - b / a);
    Ok(NoiseTable {
        zeta_free: zf,
        zeta_engaged: ze,
        acceleration_psd: psd,
        nrpe_3sigma_dsa_m: three(nd),
        nrpe_3sigma_sas_m: three(ns),
        nrpe_reduction_percent: red(three(nd), three(ns)),
        stroke_3sigma_dsa_m: three(sd),
        stroke_3sigma_sas_m: three(ss),
        stroke_reduction_percent: red(three(sd), three(ss)),
    })
}

/// A displacement PSD (m^2/Hz) as a function of frequency (Hz).
type PsdFn = Box<dyn Fn(f64) -> f64>;

/// PSDs (m^2/Hz) of NRPE and stroke of both systems on `grid` (Hz) for the configured spectra.
fn psd_curves(
    cfg: &ServoConfig,
    dsa: &DsaLoop,
    sas: &SasLoop,
    noise: &NoiseTable,
    grid: &[f64],
) -> Result<(Vec<f64>, [Vec<f64>; 4]), ServoError> {
    let (free_psd, eng_psd): (PsdFn, PsdFn) = match &cfg.vibration {
        VibrationSpectra::Model { free, engaged, .. } => {
            let s0 = noise.acceleration_psd.unwrap_or(1.0);
            let (gf, ge) = (free.tf()?, engaged.tf()?);
            (
                Box::new(move |f| s0 * gf.at(w(f)).norm_sqr()),
                Box::new(move |f| s0 * ge.at(w(f)).norm_sqr()),
            )
        }
        VibrationSpectra::Tables { free, engaged } => {
            let (a, b) = (free.clone(), engaged.clone());
            (
                Box::new(move |f| interp_loglog(&a, f)),
                Box::new(move |f| interp_loglog(&b, f)),
            )
        }
    };
    let curves = [
        grid.iter()
            .map(|&f| dsa.sensitivity(w(f)).norm_sqr() * free_psd(f))
            .collect(),
        grid.iter()
            .map(|&f| sas.sensitivity(w(f)).norm_sqr() * eng_psd(f))
            .collect(),
        grid.iter()
            .map(|&f| dsa.ym_over_v(w(f)).norm_sqr() * free_psd(f))
            .collect(),
        grid.iter()
            .map(|&f| sas.ym_over_v(w(f)).norm_sqr() * eng_psd(f))
            .collect(),
    ];
    Ok((grid.to_vec(), curves))
}

/// Log-log interpolation of a PSD table (0 outside its range).
fn interp_loglog(t: &PsdTable, f: f64) -> f64 {
    let fs = &t.frequency_hz;
    if fs.is_empty() || f < fs[0] || f > fs[fs.len() - 1] {
        return 0.0;
    }
    let i = fs.partition_point(|&x| x <= f).clamp(1, fs.len() - 1);
    let (f0, f1, p0, p1) = (fs[i - 1], fs[i], t.psd_m2_per_hz[i - 1], t.psd_m2_per_hz[i]);
    if p0 <= 0.0 || p1 <= 0.0 {
        return p0 + (p1 - p0) * (f - f0) / (f1 - f0);
    }
    let x = (f / f0).ln() / (f1 / f0).ln();
    (p0.ln() + x * (p1 / p0).ln()).exp()
}
