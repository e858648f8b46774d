use super::*;

const RANGE: (f64, f64) = (-500.0, 0.0);

#[test]
fn list_keeps_its_order_and_is_checked() {
    let got = resolve(&Levels::List(vec![-20.0, -100.0, -50.0]), RANGE).unwrap();
    assert_eq!(got, vec![-20.0, -100.0, -50.0]);
    assert_eq!(
        resolve(&Levels::List(vec![]), RANGE),
        Err(LadderError::Empty)
    );
    assert!(matches!(
        resolve(&Levels::List(vec![-10.0, f64::NAN]), RANGE),
        Err(LadderError::NonFinite { .. })
    ));
    assert_eq!(
        resolve(&Levels::List(vec![-10.0, -30.0, -10.0]), RANGE),
        Err(LadderError::Duplicate(-10.0))
    );
}

#[test]
fn levels_outside_the_open_field_range_are_named_in_the_error() {
    for bad in [0.0, -500.0, 10.0, -501.0] {
        let err = resolve(&Levels::List(vec![-10.0, bad]), RANGE).unwrap_err();
        assert_eq!(
            err,
            LadderError::OutOfRange {
                level: bad,
                lo: -500.0,
                hi: 0.0
            }
        );
        let msg = err.to_string();
        assert!(
            msg.contains(&format!("{bad}")) && msg.contains("(-500, 0)"),
            "{msg}"
        );
    }
}

#[test]
fn bad_field_ranges_are_rejected() {
    for (lo, hi) in [
        (0.0, 0.0),
        (1.0, -1.0),
        (f64::NAN, 1.0),
        (0.0, f64::INFINITY),
    ] {
        assert!(matches!(
            resolve(&Levels::List(vec![0.5]), (lo, hi)),
            Err(LadderError::BadFieldRange { .. })
        ));
    }
}

#[test]
fn range_includes_its_end_when_a_rung_lands_on_it() {
    let up = resolve(
        &Levels::Range {
            from: -400.0,
            to: -100.0,
            step: 100.0,
        },
        RANGE,
    )
    .unwrap();
    assert_eq!(up, vec![-400.0, -300.0, -200.0, -100.0]);
    let down = resolve(
        &Levels::Range {
            from: -100.0,
            to: -400.0,
            step: -100.0,
        },
        RANGE,
    )
    .unwrap();
    assert_eq!(down, vec![-100.0, -200.0, -300.0, -400.0]);
    // 0.1 is not exact in binary: the end still counts, and is exact.
    let fine = resolve(
        &Levels::Range {
            from: 0.1,
            to: 0.3,
            step: 0.1,
        },
        (0.0, 1.0),
    )
    .unwrap();
    assert_eq!(fine.len(), 3);
    assert_eq!(fine[2], 0.3);
    // An end between rungs is not included.
    let short = resolve(
        &Levels::Range {
            from: -400.0,
            to: -150.0,
            step: 100.0,
        },
        RANGE,
    )
    .unwrap();
    assert_eq!(short, vec![-400.0, -300.0, -200.0]);
    let single = resolve(
        &Levels::Range {
            from: -7.0,
            to: -7.0,
            step: -1.0,
        },
        RANGE,
    )
    .unwrap();
    assert_eq!(single, vec![-7.0]);
}

#[test]
fn range_errors_say_what_is_wrong() {
    let r = |from, to, step| resolve(&Levels::Range { from, to, step }, RANGE);
    assert_eq!(r(-400.0, -100.0, 0.0), Err(LadderError::ZeroStep));
    assert_eq!(
        r(-400.0, -100.0, -10.0),
        Err(LadderError::WrongDirection {
            from: -400.0,
            to: -100.0,
            step: -10.0
        })
    );
    assert!(r(-400.0, -100.0, -10.0)
        .unwrap_err()
        .to_string()
        .contains("use step 10"));
    assert!(matches!(
        r(-499.0, -1.0, 0.1),
        Err(LadderError::TooMany { count: 4981, .. })
    ));
    assert!(matches!(
        r(-400.0, f64::NAN, 1.0),
        Err(LadderError::NonFinite { what: "to", .. })
    ));
    assert!(matches!(
        r(-600.0, -100.0, 100.0),
        Err(LadderError::OutOfRange { level: -600.0, .. })
    ));
    assert!(matches!(
        r(-1e308, 1e308, 1.0),
        Err(LadderError::TooMany { .. })
    ));
}

#[test]
fn resolution_gives_the_multiples_strictly_inside() {
    let got = resolve(&Levels::Resolution { vertical: 100.0 }, RANGE).unwrap();
    assert_eq!(got, vec![-400.0, -300.0, -200.0, -100.0]);
    let got = resolve(&Levels::Resolution { vertical: 25.0 }, (-130.0, -40.0)).unwrap();
    assert_eq!(got, vec![-125.0, -100.0, -75.0, -50.0]);
    // Ends that are (nearly) multiples are left out.
    let got = resolve(&Levels::Resolution { vertical: 0.1 }, (0.1, 0.5)).unwrap();
    assert_eq!(got.len(), 3);
    for (g, want) in got.iter().zip([0.2, 0.3, 0.4]) {
        assert!((g - want).abs() < 1e-12);
    }
}

#[test]
fn resolution_errors() {
    let r = |v, range| resolve(&Levels::Resolution { vertical: v }, range);
    assert_eq!(r(0.0, RANGE), Err(LadderError::BadResolution(0.0)));
    assert_eq!(r(-5.0, RANGE), Err(LadderError::BadResolution(-5.0)));
    assert!(matches!(
        r(f64::INFINITY, RANGE),
        Err(LadderError::NonFinite { .. })
    ));
    assert!(matches!(
        r(100.0, (-90.0, -10.0)),
        Err(LadderError::NoneInRange { .. })
    ));
    assert!(matches!(
        r(0.1, RANGE),
        Err(LadderError::TooMany { count: 4999, .. })
    ));
    assert!(matches!(
        r(1e-300, (-1e300, 1e300)),
        Err(LadderError::TooMany { .. })
    ));
}

/// A small deterministic generator (SplitMix64) for the brute-force checks.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Every permutation of `items` (Heap's algorithm), passed to `f`.
fn permutations(items: &mut [f64], k: usize, f: &mut impl FnMut(&[f64])) {
    if k <= 1 {
        f(items);
        return;
    }
    for i in 0..k {
        permutations(items, k - 1, f);
        let j = if k.is_multiple_of(2) { i } else { 0 };
        items.swap(j, k - 1);
    }
}

#[test]
fn order_is_optimal_against_every_permutation() {
    let mut rng = Rng(7);
    for trial in 0..300 {
        let n = 1 + trial % 6;
        let mut levels: Vec<f64> = (0..n).map(|_| -500.0 * rng.next()).collect();
        // Starts below, inside and above the ladder.
        let start = -700.0 + 900.0 * rng.next();
        let chosen = order(&levels, start);
        let mut sorted = levels.clone();
        sorted.sort_by(f64::total_cmp);
        let mut again = chosen.clone();
        again.sort_by(f64::total_cmp);
        assert_eq!(again, sorted, "order must be a permutation");
        let cost = transit_cost(&chosen, start);
        let mut best = f64::INFINITY;
        permutations(&mut levels, n, &mut |p| {
            best = best.min(transit_cost(p, start))
        });
        assert!(
            cost <= best + 1e-9,
            "n={n} start={start}: {cost} > best {best}"
        );
        let lower_bound = (start - sorted[0]).abs().min((start - sorted[n - 1]).abs())
            + (sorted[n - 1] - sorted[0]);
        assert!((cost - lower_bound).abs() < 1e-9);
    }
}

#[test]
fn order_goes_to_the_nearer_end_first() {
    let ladder = [-100.0, -300.0, -200.0];
    assert_eq!(order(&ladder, -50.0), vec![-100.0, -200.0, -300.0]);
    assert_eq!(order(&ladder, -280.0), vec![-300.0, -200.0, -100.0]);
    assert_eq!(order(&ladder, -200.0), vec![-300.0, -200.0, -100.0]);
    assert!(order(&[], 3.0).is_empty());
}
