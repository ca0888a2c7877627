//! The construction of Theorem 2 (model.md §3).

mod common;

use tdfilter::model::{
    Entry::Known as K, Entry::Unknown as U, LinearDelaySystem, ParameterModel, extend,
};
use tdfilter::{A2Term, Error};

#[test]
fn paper_example_construction() {
    let e = common::paper_extended(5.0);
    assert_eq!(e.parameters, vec!["theta"]);
    assert_eq!(e.dim(), 3);
    // model.md §3, 1-based: a1[1][2] = 1, a2[2][3][2] = 1, G = diag(0, 1, 1).
    let mut a1 = nalgebra::DMatrix::zeros(3, 3);
    a1[(0, 1)] = 1.0;
    assert_eq!(e.a1, a1);
    assert_eq!(e.a1d, nalgebra::DMatrix::zeros(3, 3));
    assert_eq!(
        e.a2,
        vec![A2Term {
            i: 1,
            j: 2,
            k: 1,
            c: 1.0
        }]
    );
    let ggt = &e.g * e.g.transpose();
    assert_eq!(
        ggt,
        nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.0, 1.0, 1.0]))
    );
    assert_eq!(
        e.obs_a,
        nalgebra::DMatrix::from_row_slice(1, 3, &[1.0, 0.0, 0.0])
    );
    assert_eq!(e.c0, nalgebra::DVector::zeros(3));
    // Constant parameters in the truth by default.
    assert_eq!(
        e.noise_rows(ParameterModel::Constant).as_slice(),
        &[1.0, 1.0, 0.0]
    );
    assert_eq!(
        e.noise_rows(ParameterModel::Wiener).as_slice(),
        &[1.0, 1.0, 1.0]
    );
}

/// n = 3: unknowns in a0 and a_delay, a shared name, a known delayed entry, two noise inputs.
fn larger() -> LinearDelaySystem {
    LinearDelaySystem {
        state: tdfilter::model::StateEquation {
            delay: Some(1.0),
            a0: vec![K(2.0), U("alpha".into()), K(0.0)],
            a: vec![
                vec![K(-1.0), K(0.0), K(0.0)],
                vec![K(0.0), K(-2.0), K(1.0)],
                vec![K(0.0), K(0.0), K(-0.5)],
            ],
            a_delay: vec![
                vec![U("beta".into()), K(0.5), K(0.0)],
                vec![K(0.0), K(0.0), U("alpha".into())],
                vec![U("beta".into()), K(0.0), U("gamma".into())],
            ],
            b: tdfilter::model::Entry::known_rows([vec![1.0, 0.0], vec![0.0, 2.0], vec![0.5, 0.0]]),
            bu: vec![],
            bu_delay: vec![],
            input_delay: None,
            delayed: vec![],
        },
        observation: tdfilter::model::ObservationEquation {
            a0: tdfilter::model::Entry::known([0.0, 1.0]),
            a: tdfilter::model::Entry::known_rows([vec![1.0, 0.0, 0.0], vec![0.0, 0.0, 1.0]]),
            b: tdfilter::model::Entry::known_rows([vec![1.0, 0.0], vec![0.0, 0.5]]),
            noise_std: vec![],
            samples: Default::default(),
            du: vec![],
        },
        intensities: [("beta".to_string(), 4.0)].into_iter().collect(),
        values: Default::default(),
        sample_dt: None,
        substeps: 1,
    }
}

#[test]
fn larger_system_follows_rules_1_to_3() {
    let e = extend(&larger()).unwrap();
    // Rule 3 order: a0 unknowns first (alpha), then a_delay row by row (beta, [alpha], [beta], gamma).
    assert_eq!(e.parameters, vec!["alpha", "beta", "gamma"]);
    let (n, big_n) = (3, 6);
    assert_eq!(e.dim(), big_n);
    // Rule 1: known a0 -> c0; unknown a0_1 = alpha -> a1[1][n + 0] = 1.
    assert_eq!(e.c0.as_slice(), &[2.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let mut a1 = nalgebra::DMatrix::zeros(big_n, big_n);
    a1[(0, 0)] = -1.0;
    a1[(1, 1)] = -2.0;
    a1[(1, 2)] = 1.0;
    a1[(2, 2)] = -0.5;
    a1[(1, n)] = 1.0;
    assert_eq!(e.a1, a1);
    // Rule 2: known delayed entry -> a1d.
    let mut a1d = nalgebra::DMatrix::zeros(big_n, big_n);
    a1d[(0, 1)] = 0.5;
    assert_eq!(e.a1d, a1d);
    // Unknown a_delay_ij = θ_k -> a2[i][n+k][j] = 1, each entry its own term (shared names included).
    let expected = vec![
        A2Term {
            i: 0,
            j: n + 1,
            k: 0,
            c: 1.0,
        }, // beta  x1(t-h) in row 1
        A2Term {
            i: 1,
            j: n,
            k: 2,
            c: 1.0,
        }, // alpha x3(t-h) in row 2
        A2Term {
            i: 2,
            j: n + 1,
            k: 0,
            c: 1.0,
        }, // beta  x1(t-h) in row 3
        A2Term {
            i: 2,
            j: n + 2,
            k: 2,
            c: 1.0,
        }, // gamma x3(t-h) in row 3
    ];
    assert_eq!(e.a2, expected);
    // G = diag[b, sqrt(q) I]: beta has intensity 4 -> 2.
    assert_eq!(e.g.nrows(), big_n);
    assert_eq!(e.g.ncols(), 2 + 3);
    assert_eq!(
        e.g.view((0, 0), (3, 2)),
        nalgebra::DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 2.0, 0.5, 0.0])
    );
    assert_eq!((e.g[(3, 2)], e.g[(4, 3)], e.g[(5, 4)]), (1.0, 2.0, 1.0));
    // Observation matrix of z: [A, 0].
    assert_eq!(e.obs_a.ncols(), big_n);
    assert!(e.obs_a.columns(n, 3).iter().all(|v| *v == 0.0));
    // Fixed size: G (6 x 5) padded, B (2 x 2) kept: G Gᵀ preserved.
    let model = e.to_model::<6, 2>(0.0).unwrap();
    let g = tdfilter::Coefficients::g(model.coefficients(), 0.0);
    let ggt = g * g.transpose();
    let expected_ggt = &e.g * e.g.transpose();
    assert!(
        ggt.iter()
            .zip(expected_ggt.iter())
            .all(|(a, b)| (a - b).abs() < 1e-12)
    );
}

#[test]
fn more_noise_inputs_than_states_keeps_g_gt() {
    let mut sys = common::paper_system(1.0);
    sys.state.b =
        tdfilter::model::Entry::known_rows([vec![0.3, 0.0, 0.4, 1.0], vec![1.0, 2.0, 0.0, 0.1]]);
    let e = extend(&sys).unwrap();
    assert_eq!(e.g.ncols(), 5); // 4 + 1 > N = 3: replaced by a square factor
    let model = e.to_model::<3, 1>(0.0).unwrap();
    let g = tdfilter::Coefficients::g(model.coefficients(), 0.0);
    let (a, b) = (g * g.transpose(), &e.g * e.g.transpose());
    for i in 0..3 {
        for j in 0..3 {
            approx::assert_relative_eq!(a[(i, j)], b[(i, j)], epsilon = 1e-12);
        }
    }
}

/// An unknown in the undelayed `a` is a parameter (numbered after those of `a_delay`) with a
/// bilinear term in the current state, `a2_now[i][n+k][j] = 1` (model.md §3, rule 3); an
/// unknown in the observation still needs a value.
#[test]
fn unknown_in_undelayed_matrix_is_a_parameter_with_a_current_bilinear_term() {
    let mut sys = common::paper_system(1.0);
    sys.state.a[0][1] = U("omega".into());
    let e = extend(&sys).unwrap();
    assert_eq!(e.parameters, vec!["theta".to_string(), "omega".to_string()]);
    assert_eq!(
        e.a2_now,
        vec![A2Term {
            i: 0,
            j: 3,
            k: 1,
            c: 1.0
        }]
    );
    assert_eq!(e.a1[(0, 1)], 0.0, "the known part of a holds no 1 there");
    let mut sys = common::paper_system(1.0);
    sys.observation.a[0][0] = U("gain".into());
    assert_eq!(
        extend(&sys),
        Err(Error::ConstantOnly {
            name: "gain".into(),
            position: "observation.a[0][0]".into(),
        })
    );
}

#[test]
fn intensity_for_unused_parameter_is_rejected() {
    let mut sys = common::paper_system(1.0);
    sys.intensities.insert("thetta".into(), 1.0);
    assert!(matches!(extend(&sys), Err(Error::UnusedParameter { name, .. }) if name == "thetta"));
}

#[test]
fn no_unknowns_gives_the_plain_system() {
    let mut sys = common::paper_system(1.0);
    sys.state.a_delay[1][1] = K(-0.2);
    let e = extend(&sys).unwrap();
    assert!(e.parameters.is_empty());
    assert_eq!(e.dim(), 2);
    assert!(e.a2.is_empty());
    assert_eq!(e.a1d[(1, 1)], -0.2);
}
