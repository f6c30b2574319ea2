//! Unit tests of the calibration subsystem.

use super::*;

#[test]
fn double_quoted_strings_read_back_unchanged() {
    for s in [
        "plain",
        "a: b",
        "quote \" and \\ back",
        "tab\tnew\nline",
        "bell\u{7}",
        "# not a comment",
        "",
    ] {
        let back: String = yaml::from_str(&double_quoted(s)).unwrap();
        assert_eq!(back, s);
    }
}

#[test]
fn a_clear_band_pulls_to_the_nearer_edge_in_ratio() {
    // [1, 615] Hz: 282 Hz is nearer 615 in ratio (2.2×) than 1 Hz (282×).
    assert_eq!(Quantity::clear_edge(1.0, 615.0, 282.0), 615.0);
    assert_eq!(Quantity::clear_edge(500.0, 1000.0, 600.0), 500.0);
    assert_eq!(Quantity::clear_edge(500.0, 1000.0, 800.0), 1000.0);
    assert_eq!(Quantity::clear_edge(0.0, 615.0, 1.0), 615.0);
}

#[test]
fn paths_parse_and_reject_bad_syntax() {
    assert_eq!(
        parse_path("shafts[1].elements[2].outer_diameter_mm").unwrap(),
        vec![
            Segment::Key("shafts".into()),
            Segment::Index(1),
            Segment::Key("elements".into()),
            Segment::Index(2),
            Segment::Key("outer_diameter_mm".into()),
        ]
    );
    assert!(parse_path("shafts[x].a").is_err());
    assert!(parse_path("shafts[1.a").is_err());
    assert!(parse_path("[0]").is_err());
}

#[test]
fn get_and_set_walk_the_tree_and_name_what_is_missing() {
    let mut v: Value = yaml::from_str("a:\n  - { k: 2.0, s: text }\n  - { k: 3 }\n").unwrap();
    assert_eq!(get_value(&v, "a[1].k").unwrap(), 3.0);
    set_value(&mut v, "a[0].k", 5.5).unwrap();
    assert_eq!(get_value(&v, "a[0].k").unwrap(), 5.5);
    let e = get_value(&v, "a[0].q").unwrap_err().to_string();
    assert!(e.contains("no key \"q\"") && e.contains("keys k, s"), "{e}");
    let e = get_value(&v, "a[7].k").unwrap_err().to_string();
    assert!(e.contains("index 7 out of range"), "{e}");
    let e = get_value(&v, "a[0].s").unwrap_err().to_string();
    assert!(e.contains("not a number"), "{e}");
}

#[test]
fn eigenvalue_derivative_of_a_single_dof_oscillator_is_analytic() {
    // m λ² + c λ + k = 0: dλ/dk = −1/(2mλ + c).
    let (m, c, k) = (2.0, 0.4, 800.0);
    let a = Mats {
        m: DMatrix::from_element(1, 1, m),
        d: DMatrix::from_element(1, 1, c),
        k: DMatrix::from_element(1, 1, k),
    };
    let disc = Complex64::new(c * c - 4.0 * m * k, 0.0).sqrt();
    let lambda = (-c + disc) / (2.0 * m);
    let dk = Mats {
        m: DMatrix::zeros(1, 1),
        d: DMatrix::zeros(1, 1),
        k: DMatrix::from_element(1, 1, 1.0),
    };
    let got = eigen_derivatives(&a, lambda, &[Complex64::new(1.0, 0.0)], &[dk]).unwrap()[0];
    let want = -1.0 / (2.0 * m * lambda + c);
    assert!((got - want).norm() < 1e-9 * want.norm(), "{got} vs {want}");
}
