//! Tests of the estimator: shifts recovered, errors, and bit-identity across SIMD levels,
//! streams, windows and level taps.

use super::levels::groups;
use super::*;
use crate::synthetic::same_bits;

fn texture(w: usize, h: usize, dx: f64, dy: f64) -> Vec<u8> {
    crate::synthetic::sine_texture(w, h, dx, dy, [0.31, 0.23, 0.11]).data
}

/// Four frames of the texture moving by `step` px a frame.
fn moving(w: usize, h: usize, (dx, dy): (f64, f64)) -> Vec<Vec<u8>> {
    (0..4)
        .map(|i| texture(w, h, dx * i as f64, dy * i as f64))
        .collect()
}

#[test]
fn levels_go_in_groups_coarse_first() {
    assert_eq!(groups(4).collect::<Vec<_>>(), [(0, 4)]);
    assert_eq!(groups(20).collect::<Vec<_>>(), [(4, 20), (0, 4)]);
    assert_eq!(groups(32).collect::<Vec<_>>(), [(16, 32), (0, 16)]);
}

#[test]
fn recovers_a_shift() {
    let (w, h) = (96, 80);
    let a = texture(w, h, 0.0, 0.0);
    let b = texture(w, h, 1.5, -0.75);
    for window in [Window::Box, Window::Gaussian] {
        let mut fb = Farneback::new(FarnebackParams {
            window,
            ..FarnebackParams::PAPER
        })
        .unwrap();
        let flow = fb
            .compute(
                GrayView::new(w, h, &a).unwrap(),
                GrayView::new(w, h, &b).unwrap(),
            )
            .unwrap();
        let c = flow.get(w / 2, h / 2).unwrap();
        assert!(
            (c[0] - 1.5).abs() < 0.05 && (c[1] + 0.75).abs() < 0.05,
            "{c:?}"
        );
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let mut fb = Farneback::new(FarnebackParams::PAPER).unwrap();
    let small = vec![0u8; 31 * 40];
    let v = GrayView::new(31, 40, &small).unwrap();
    assert!(matches!(
        fb.compute(v, v),
        Err(FlowError::ImageTooSmall { .. })
    ));
    let a = vec![0u8; 40 * 40];
    let b = vec![0u8; 41 * 40];
    assert!(matches!(
        fb.compute(
            GrayView::new(40, 40, &a).unwrap(),
            GrayView::new(41, 40, &b).unwrap()
        ),
        Err(FlowError::SizeMismatch { .. })
    ));
    for bad in [
        FarnebackParams {
            pyr_scale: 1.0,
            ..FarnebackParams::PAPER
        },
        FarnebackParams {
            pyr_scale: 0.0,
            ..FarnebackParams::PAPER
        },
        FarnebackParams {
            pyr_scale: f64::NAN,
            ..FarnebackParams::PAPER
        },
        FarnebackParams {
            winsize: 1,
            ..FarnebackParams::PAPER
        },
        FarnebackParams {
            iterations: 0,
            ..FarnebackParams::PAPER
        },
        FarnebackParams {
            poly_n: 0,
            ..FarnebackParams::PAPER
        },
        FarnebackParams {
            poly_sigma: f64::INFINITY,
            ..FarnebackParams::PAPER
        },
        FarnebackParams {
            poly_sigma: 1e-3,
            ..FarnebackParams::PAPER
        },
    ] {
        let e = Farneback::new(bad).unwrap_err();
        assert!(matches!(e, FlowError::InvalidParameter { .. }), "{e}");
    }
    let mut init = Farneback::new(FarnebackParams {
        use_initial_flow: true,
        ..FarnebackParams::PAPER
    })
    .unwrap();
    let v = GrayView::new(40, 40, &a).unwrap();
    let mut f = FlowField::new(10, 10);
    assert!(matches!(
        init.calc(v, v, &mut f),
        Err(FlowError::InitialFlowSize { .. })
    ));
}

#[test]
fn simd_paths_are_bit_identical() {
    use super::super::simd;
    let (w, h) = (130, 97);
    let a = texture(w, h, 0.0, 0.0);
    let b = texture(w, h, 2.2, 1.1);
    let (va, vb) = (
        GrayView::new(w, h, &a).unwrap(),
        GrayView::new(w, h, &b).unwrap(),
    );
    for window in [Window::Box, Window::Gaussian] {
        let p = FarnebackParams {
            window,
            ..FarnebackParams::PAPER
        };
        let _guard = simd::FORCE_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let builds: Vec<(u8, FlowField)> = simd::available()
            .into_iter()
            .map(|l| {
                simd::force(l);
                (l, Farneback::new(p).unwrap().compute(va, vb).unwrap())
            })
            .collect();
        simd::force(0);
        let portable = &builds[0].1;
        for (l, wide) in &builds[1..] {
            assert!(
                same_bits(wide.data(), portable.data()),
                "{window:?}: level {l} differs from the portable build"
            );
        }
    }
}

/// In a stream (each call's first frame is the previous call's second one) the first
/// frame's expansions are reused; the flow is bit for bit that of a fresh estimator.
#[test]
fn stream_reuse_is_bit_identical() {
    let (w, h) = (130, 97);
    let frames = moving(w, h, (0.7, -0.4));
    let view = |i: usize| GrayView::new(w, h, &frames[i]).unwrap();
    for window in [Window::Box, Window::Gaussian] {
        let p = FarnebackParams {
            window,
            ..FarnebackParams::PAPER
        };
        let mut stream = Farneback::new(p).unwrap();
        let mut flow = FlowField::default();
        // 0→1, 1→2 (reuse), 2→3 (reuse), 1→0 (no reuse), 0→1 (reuse).
        for (a, b) in [(0, 1), (1, 2), (2, 3), (1, 0), (0, 1)] {
            stream.calc(view(a), view(b), &mut flow).unwrap();
            let fresh = Farneback::new(p)
                .unwrap()
                .compute(view(a), view(b))
                .unwrap();
            assert!(same_bits(flow.data(), fresh.data()), "{window:?} {a}→{b}");
        }
    }
}

#[test]
fn initial_flow_is_used() {
    let (w, h) = (96, 80);
    let a = texture(w, h, 0.0, 0.0);
    let b = texture(w, h, 6.0, 0.0);
    let (va, vb) = (
        GrayView::new(w, h, &a).unwrap(),
        GrayView::new(w, h, &b).unwrap(),
    );
    // One level only: a 6-px shift is beyond reach without a good start.
    let p = FarnebackParams {
        levels: 0,
        ..FarnebackParams::PAPER
    };
    let cold = Farneback::new(p).unwrap().compute(va, vb).unwrap();
    let mut warm = Farneback::new(FarnebackParams {
        use_initial_flow: true,
        ..p
    })
    .unwrap();
    let mut f = FlowField::from_data(w, h, [5.5f32, 0.0].repeat(w * h)).unwrap();
    warm.calc(va, vb, &mut f).unwrap();
    let (c, wm) = (cold.get(48, 40).unwrap(), f.get(48, 40).unwrap());
    assert!((wm[0] - 6.0).abs() < 0.1, "warm {wm:?}");
    assert!(
        (c[0] - 6.0).abs() > (wm[0] - 6.0).abs(),
        "cold {c:?} warm {wm:?}"
    );
    // With a pyramid the initial flow is area-resampled to the coarsest level.
    let mut warm = Farneback::new(FarnebackParams {
        use_initial_flow: true,
        ..FarnebackParams::PAPER
    })
    .unwrap();
    let mut f = FlowField::from_data(w, h, [5.5f32, 0.0].repeat(w * h)).unwrap();
    warm.calc(va, vb, &mut f).unwrap();
    let wm = f.get(48, 40).unwrap();
    assert!((wm[0] - 6.0).abs() < 0.1, "warm pyramid {wm:?}");
}

/// The flow of a window equals the whole field's there (up to the rounding of the box
/// window's running sums), in a stream too, for windows anywhere in the frame.
#[test]
fn a_window_has_the_whole_fields_values() {
    let (w, h) = (150, 110);
    let frames = moving(w, h, (1.3, -0.6));
    let view = |i: usize| GrayView::new(w, h, &frames[i]).unwrap();
    let windows = [
        Region::central(w, h),
        Region {
            cols: 0..20,
            rows: 0..15,
        },
        Region {
            cols: 140..150,
            rows: 50..110,
        },
        Region {
            cols: 75..76,
            rows: 3..4,
        },
        Region::full(w, h),
    ];
    for window in [Window::Box, Window::Gaussian] {
        let p = FarnebackParams {
            window,
            ..FarnebackParams::PAPER
        };
        for r in &windows {
            let mut stream = Farneback::new(p).unwrap();
            let mut part = FlowField::default();
            for (a, b) in [(0, 1), (1, 2), (2, 3), (1, 0)] {
                stream.calc_window(view(a), view(b), r, &mut part).unwrap();
                let whole = Farneback::new(p)
                    .unwrap()
                    .compute(view(a), view(b))
                    .unwrap();
                assert_eq!((part.width(), part.height()), (r.width(), r.height()));
                for (j, y) in r.rows.clone().enumerate() {
                    for (i, x) in r.cols.clone().enumerate() {
                        let (got, want) = (part.get(i, j).unwrap(), whole.get(x, y).unwrap());
                        for c in 0..2 {
                            assert!(
                                (got[c] - want[c]).abs() <= 1e-5,
                                "{window:?} {r:?} {a}→{b} ({x}, {y}): {got:?} vs {want:?}"
                            );
                        }
                    }
                }
            }
            assert_eq!(stream.completed_calls(), 0, "{r:?}");
        }
    }
}

/// A coarser level's flow, computed alone (`calc_window_at`) or kept from a finer call
/// (`set_level_tap`), is the same: bit for bit with the Gaussian window, up to the running
/// sums' rounding with the box; a tap outside what the finer call computes is absent.
#[test]
fn a_level_tap_has_the_coarser_calls_values() {
    let (w, h) = (160, 120);
    let frames = moving(w, h, (2.3, -1.1));
    let view = |i: usize| GrayView::new(w, h, &frames[i]).unwrap();
    let half = Region::central(w / 2, h / 2);
    for window in [Window::Box, Window::Gaussian] {
        let p = FarnebackParams {
            window,
            ..FarnebackParams::PAPER
        };
        let mut fine = Farneback::new(p).unwrap();
        fine.set_max_threads(1);
        fine.set_level_tap(Some((1, half.clone()))).unwrap();
        let mut alone = Farneback::new(p).unwrap();
        alone.set_max_threads(1);
        let (mut out, mut coarse) = (FlowField::default(), FlowField::default());
        assert!(fine.level_tap().is_none());
        for (a, b) in [(0, 1), (1, 2), (2, 3), (1, 0)] {
            fine.calc_window(view(a), view(b), &Region::central(w, h), &mut out)
                .unwrap();
            alone
                .calc_window_at(view(a), view(b), 1, &half, &mut coarse)
                .unwrap();
            let tap = fine.level_tap().expect("the tap is inside the cone");
            assert_eq!((tap.width(), tap.height()), (half.width(), half.height()));
            for (t, c) in tap.data().iter().zip(coarse.data()) {
                match window {
                    Window::Gaussian => assert_eq!(t.to_bits(), c.to_bits()),
                    Window::Box => assert!((t - c).abs() <= 1e-5, "{t} vs {c}"),
                }
            }
            // The level image: the second frame's, at half size.
            let (lw, lh, img) = fine.last_level_image(1).unwrap();
            assert_eq!((lw, lh, img.len()), (w / 2, h / 2, w * h / 4));
            assert_eq!(alone.last_level_image(1).unwrap().2, img);
        }
        // The last pair, 1 → 0, at half resolution: 2.3 px / 2 to the left, 1.1 / 2 down.
        let c = coarse.get(half.width() / 2, half.height() / 2).unwrap();
        assert!(
            (c[0] + 1.15).abs() < 0.1 && (c[1] - 0.55).abs() < 0.1,
            "{c:?}"
        );
        // Level 0 is not computed by a level-1 call.
        assert!(alone.last_level_image(0).is_none());
        // The whole of level 1 is beyond a small window's cone: no tap.
        fine.set_level_tap(Some((1, Region::full(w / 2, h / 2))))
            .unwrap();
        let small = Region {
            cols: 70..90,
            rows: 50..70,
        };
        fine.calc_window(view(0), view(1), &small, &mut out)
            .unwrap();
        assert!(fine.level_tap().is_none());
    }
    // A failed call leaves neither the last tap nor the last level images.
    let mut fb = Farneback::new(FarnebackParams::PAPER).unwrap();
    fb.set_level_tap(Some((1, half.clone()))).unwrap();
    let mut out = FlowField::default();
    fb.calc_window(view(0), view(1), &Region::central(w, h), &mut out)
        .unwrap();
    assert!(fb.level_tap().is_some() && fb.last_level_image(1).is_some());
    let small = GrayView::new(8, 8, &frames[0][..64]).unwrap();
    assert!(fb.calc_window(small, small, &half, &mut out).is_err());
    assert!(fb.level_tap().is_none() && fb.last_level_image(1).is_none());
    let mut fb = Farneback::new(FarnebackParams::PAPER).unwrap();
    assert!(fb.set_level_tap(Some((0, half.clone()))).is_err());
    assert!(fb.set_level_tap(Some((4, half.clone()))).is_err());
    let v = view(0);
    assert!(fb
        .calc_window_at(v, v, 9, &half, &mut FlowField::default())
        .is_err());
    let beyond = Region {
        cols: 0..w / 2 + 1,
        rows: 0..4,
    };
    assert!(fb
        .calc_window_at(v, v, 1, &beyond, &mut FlowField::default())
        .is_err());
}

/// A displacement beyond the margin of the second frame's expansion makes the call use the
/// whole expansion: the values stay those of the whole field.
#[test]
fn a_large_motion_completes_the_expansion() {
    // 40 px: within reach of a four-level pyramid, beyond the 20-px margin at 640×480.
    let (w, h) = (640, 480);
    // Value noise of 48-px and 5-px cells (smoothly interpolated random values), moved by
    // 40 px.
    let mut rnd = crate::synthetic::noise(4);
    let mut octave = |cell: usize| {
        let (gw, gh) = ((w + 40) / cell + 3, h / cell + 3);
        let grid: Vec<f64> = (0..gw * gh).map(|_| rnd() as f64).collect();
        move |x: f64, y: f64| {
            let (fx, fy) = (x / cell as f64, y / cell as f64);
            let (ix, iy) = (fx.floor() as usize, fy.floor() as usize);
            let s = |t: f64| t * t * (3.0 - 2.0 * t);
            let (tx, ty) = (s(fx - ix as f64), s(fy - iy as f64));
            let g = |i: usize, j: usize| grid[j * gw + i];
            let top = g(ix, iy) * (1.0 - tx) + g(ix + 1, iy) * tx;
            let bottom = g(ix, iy + 1) * (1.0 - tx) + g(ix + 1, iy + 1) * tx;
            top * (1.0 - ty) + bottom * ty
        }
    };
    let (coarse, fine) = (octave(48), octave(5));
    let frame = |dx: f64| -> Vec<u8> {
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64 + 40.0 - dx, (i / w) as f64);
                let v = 128.0 + 70.0 * coarse(x, y) + 40.0 * fine(x, y);
                v.round().clamp(0.0, 255.0) as u8
            })
            .collect()
    };
    let (a, b) = (frame(0.0), frame(40.0));
    let (va, vb) = (
        GrayView::new(w, h, &a).unwrap(),
        GrayView::new(w, h, &b).unwrap(),
    );
    let p = FarnebackParams::PAPER;
    let r = Region::central(w, h);
    let mut fb = Farneback::new(p).unwrap();
    let mut part = FlowField::default();
    fb.calc_window(va, vb, &r, &mut part).unwrap();
    let whole = Farneback::new(p).unwrap().compute(va, vb).unwrap();
    let c = whole.get(w / 2, h / 2).unwrap();
    assert!((c[0] - 40.0).abs() < 2.0, "{c:?}");
    assert_eq!(fb.completed_calls(), 1);
    for (j, y) in r.rows.clone().enumerate() {
        for (i, x) in r.cols.clone().enumerate() {
            let (got, want) = (part.get(i, j).unwrap(), whole.get(x, y).unwrap());
            assert!((got[0] - want[0]).abs() <= 1e-4 && (got[1] - want[1]).abs() <= 1e-4);
        }
    }
    // A small motion afterwards needs no completion.
    fb.calc_window(va, va, &r, &mut part).unwrap();
    assert_eq!(fb.completed_calls(), 1);
}

#[test]
fn a_bad_window_is_an_error() {
    let (w, h) = (64, 48);
    let a = texture(w, h, 0.0, 0.0);
    let v = GrayView::new(w, h, &a).unwrap();
    let mut fb = Farneback::new(FarnebackParams::PAPER).unwrap();
    let mut f = FlowField::default();
    for r in [
        Region {
            cols: 10..10,
            rows: 0..5,
        },
        Region {
            cols: 0..65,
            rows: 0..5,
        },
        Region {
            cols: 0..5,
            rows: 40..49,
        },
    ] {
        let e = fb.calc_window(v, v, &r, &mut f).unwrap_err();
        assert!(e.to_string().contains("window"), "{e}");
    }
    let mut init = Farneback::new(FarnebackParams {
        use_initial_flow: true,
        ..FarnebackParams::PAPER
    })
    .unwrap();
    let e = init
        .calc_window(v, v, &Region::central(w, h), &mut f)
        .unwrap_err();
    assert!(e.to_string().contains("use_initial_flow"), "{e}");
}
