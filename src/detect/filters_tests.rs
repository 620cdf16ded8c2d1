//! Tests of the filters' passes: separable terms against full filters, skipped zero stretches, tiny levels.

use super::*;

fn feats(rows: usize, cols: usize) -> Fhog {
    let planes = (0..PLANES * rows * cols).map(|i| ((i * 13) % 29) as f32 / 29.0).collect();
    Fhog { rows, cols, planes }
}

fn bank_pair(taps: usize) -> (FilterBank, FilterBank) {
    let row: Vec<f32> = (0..taps).map(|i| (i as f32 - 4.5) / 7.0).collect();
    let col: Vec<f32> = (0..taps).map(|i| 1.0 / (1.0 + i as f32)).collect();
    let sep = FilterBank::Separable {
        terms: vec![Term::new(3, &SeparablePair { row: row.clone(), col: col.clone() })],
    };
    let mut filters = vec![vec![0.0f32; taps * taps]; PLANES];
    for r in 0..taps {
        for c in 0..taps {
            filters[3][r * taps + c] = col[r] * row[c];
        }
    }
    (sep, FilterBank::Full { rows: taps, cols: taps, filters })
}

#[test]
fn separable_and_full_filters_agree() {
    for (taps, rows, cols) in [(10, 14, 23), (10, 27, 40), (7, 12, 30)] {
        let f = feats(rows, cols);
        let (sep, full) = bank_pair(taps);
        let mut outs = vec![Saliency::default(), Saliency::default()];
        saliencies(&[&sep, &full], &f, &mut outs, &mut Scratch::default());
        let area = outs[0].area.unwrap();
        assert_eq!(outs[1].area, Some(area));
        assert_eq!(area.cols(), cols - taps + 1);
        for r in area.top..=area.bottom {
            for c in area.left..=area.right {
                let (a, b) = (outs[0].at(area, r, c), outs[1].at(area, r, c));
                assert!((a - b).abs() < 1e-5, "{a} vs {b}");
            }
        }
    }
}

#[test]
fn skipped_zero_stretches_change_no_score() {
    // Plane 3 blank except a few patches: most chunks are skipped, some computed.
    let (rows, cols) = (27, 61);
    let mut f = feats(rows, cols);
    let plane = &mut f.planes[3 * rows * cols..][..rows * cols];
    for (i, v) in plane.iter_mut().enumerate() {
        let (r, c) = (i / cols, i % cols);
        if !((5..9).contains(&r) && (20..23).contains(&c) || r == 17 && c > 50) {
            *v = 0.0;
        }
    }
    let (sep, full) = bank_pair(10);
    let mut outs = vec![Saliency::default(), Saliency::default()];
    saliencies(&[&sep, &full], &f, &mut outs, &mut Scratch::default());
    let area = outs[0].area.unwrap();
    let mut nonzero = 0;
    for r in area.top..=area.bottom {
        for c in area.left..=area.right {
            let (a, b) = (outs[0].at(area, r, c), outs[1].at(area, r, c));
            assert!((a - b).abs() < 1e-5, "{a} vs {b} at {r},{c}");
            nonzero += usize::from(a != 0.0);
        }
    }
    assert!(nonzero > 0);
}

#[test]
fn small_levels_have_no_area() {
    let pair = SeparablePair { row: vec![1.0; 10], col: vec![1.0; 10] };
    let bank = FilterBank::Separable { terms: vec![Term::new(0, &pair)] };
    let (mut outs, mut s) = (vec![Saliency::default()], Scratch::default());
    saliencies(&[&bank], &feats(9, 40), &mut outs, &mut s);
    assert_eq!(outs[0].area, None);
    saliencies(&[&bank], &Fhog::default(), &mut outs, &mut s);
    assert_eq!(outs[0].area, None);
    saliencies(&[&bank], &feats(10, 10), &mut outs, &mut s);
    assert_eq!(outs[0].area, Some(Area { top: 5, left: 5, bottom: 5, right: 5 }));
}
