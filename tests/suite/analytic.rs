//! The closed-form damped oscillator against independently computed values.
// Reference values keep the 20 digits mpmath printed; the table is a plain tuple list.

use motes::{ConfigError, DampedOscillator, Parameter, Regime};

/// (m, k, b, x0, v0, t, x(t), v(t)): from `tests/data/gen_oscillator_vectors.py` (mpmath,
/// 50 digits, characteristic-root formulation).
const VECTORS: [(f64, f64, f64, f64, f64, f64, f64, f64); 13] = [
    (1.0, 4.0, 0.4, 1.0, 0.0, 1.0, -0.2580702634395464073, -1.5032310042519775355),
    (1.0, 4.0, 0.4, 1.0, 0.0, 10.0, 0.079116023618962471866, -0.23599483911288187058),
    (2.0, 3.0, 0.5, -0.5, 2.0, 3.7, -0.91659798680133815391, -0.5087964673242898622),
    (1.0, 1.0, 0.0, 1.0, 0.0, 2.5, -0.80114361554693371483, -0.59847214410395649405),
    (1.0, 1.0, 0.0, 0.0, 1.0, 100.0, -0.50636564110975879366, 0.8623188722876839341),
    (1.0, 4.0, 4.0, 1.0, 0.0, 1.0, 0.40600584970983807568, -0.54134113294645076758),
    (2.0, 2.0, 4.0, 0.3, -1.0, 2.0, -0.14886881156027396559, 0.054134113294645079763),
    (1.0, 4.0, 10.0, 1.0, 0.0, 1.0, 0.68874040862578165145, -0.28746821787558391998),
    (0.5, 1.0, 3.0, -1.0, 4.0, 5.0, -0.052910752719452539691, 0.0187435647834570771),
    (1.0, 1.0, 2.0000001, 1.0, 0.0, 3.0, 0.19914829587563582866, -0.14936120510359171692),
    (1.0, 1.0, 1.9999999, 1.0, 0.0, 3.0, 0.19914825106727432117, -0.14936120510359171692),
    (1.0, 0.0, 1.0, 1.0, 2.0, 4.0, 2.9633687222225316394, 0.036631277777468360587),
    (3.0, 50.0, 1.0, 0.01, 0.0, 0.25, 0.0053558579590468338106, -0.033390600794715074474),
];

#[test]
fn matches_independent_reference_values() {
    for (m, k, b, x0, v0, t, x, v) in VECTORS {
        let got = DampedOscillator::new(m, k, b).unwrap().state_at(x0, v0, t);
        // Tolerance: 1e-13 absolute; the t = 100 case loses ~100 ulp of phase in cos(wt).
        let tol = if t > 50.0 { 1e-12 } else { 1e-13 };
        assert!((got.position - x).abs() < tol, "x for {m} {k} {b} {x0} {v0} {t}: {} vs {x}", got.position);
        assert!((got.velocity - v).abs() < tol, "v for {m} {k} {b} {x0} {v0} {t}: {} vs {v}", got.velocity);
    }
}

#[test]
fn regimes_are_classified() {
    let table = [
        ((1.0, 4.0, 0.4), Regime::Underdamped),
        ((1.0, 4.0, 4.0), Regime::CriticallyDamped),
        ((2.0, 2.0, 4.0), Regime::CriticallyDamped),
        ((1.0, 4.0, 10.0), Regime::Overdamped),
        ((1.0, 0.0, 0.0), Regime::CriticallyDamped),
        ((1.0, 0.0, 1.0), Regime::Overdamped),
    ];
    for ((m, k, b), regime) in table {
        assert_eq!(DampedOscillator::new(m, k, b).unwrap().regime(), regime, "{m} {k} {b}");
    }
}

#[test]
fn initial_conditions_are_reproduced_and_the_ode_holds() {
    // x(0) = x0, v(0) = v0, and m x'' + b x' + k x = 0 by central differences of v.
    for (m, k, b, x0, v0, t, _, _) in VECTORS {
        let osc = DampedOscillator::new(m, k, b).unwrap();
        let at0 = osc.state_at(x0, v0, 0.0);
        assert!((at0.position - x0).abs() < 1e-15 && (at0.velocity - v0).abs() < 1e-15);
        let h = 1e-5;
        let (lo, mid, hi) = (osc.state_at(x0, v0, t - h), osc.state_at(x0, v0, t), osc.state_at(x0, v0, t + h));
        let accel = (hi.velocity - lo.velocity) / (2.0 * h);
        let residual = m * accel + b * mid.velocity + k * mid.position;
        assert!(residual.abs() < 1e-7, "residual {residual} for {m} {k} {b}");
        let dxdt = (hi.position - lo.position) / (2.0 * h);
        assert!((dxdt - mid.velocity).abs() < 1e-7);
    }
}

#[test]
fn large_times_neither_overflow_nor_lose_decay() {
    let over = DampedOscillator::new(1.0, 1.0, 100.0).unwrap().state_at(1.0, 0.0, 1e4);
    assert!(over.position.is_finite() && over.position > 0.0 && over.position < 1.0);
    let under = DampedOscillator::new(1.0, 1.0, 0.1).unwrap().state_at(1.0, 0.0, 1e5);
    assert!(under.position.abs() < 1e-300);
}

#[test]
fn continuous_across_the_critical_boundary() {
    let crit = DampedOscillator::new(1.0, 1.0, 2.0).unwrap().state_at(1.0, 0.5, 2.0);
    for b in [2.0 - 1e-9, 2.0 + 1e-9] {
        let near = DampedOscillator::new(1.0, 1.0, b).unwrap().state_at(1.0, 0.5, 2.0);
        assert!((near.position - crit.position).abs() < 1e-8, "{b}");
        assert!((near.velocity - crit.velocity).abs() < 1e-8, "{b}");
    }
}

#[test]
fn rejects_bad_parameters() {
    let mass = ConfigError::InvalidParameter { parameter: Parameter::Mass, index: None };
    assert_eq!(DampedOscillator::new(0.0, 1.0, 1.0), Err(mass));
    assert_eq!(DampedOscillator::new(f64::NAN, 1.0, 1.0), Err(mass));
    assert_eq!(
        DampedOscillator::new(1.0, -1.0, 1.0),
        Err(ConfigError::InvalidParameter { parameter: Parameter::Stiffness, index: None })
    );
    assert_eq!(
        DampedOscillator::new(1.0, 1.0, f64::INFINITY),
        Err(ConfigError::InvalidParameter { parameter: Parameter::Damping, index: None })
    );
}
