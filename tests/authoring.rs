//! Authoring with renormalized noise (issue 4, items 5-7; seed Fig. 1, 11-13, 16, 17): each
//! test checks the property a feature promises. (The figure set is `app/tests/figures.rs`.)
//!
//! Run: `cargo test --release --test authoring -- --nocapture` (prints the measured numbers).

use gabornorm::analysis::local_std;
use gabornorm::authoring::*;
use gabornorm::field::{Edges, Field};
use gabornorm::fourier::gaussian_filter;
use gabornorm::fourier::*;
use gabornorm::spectrum::{QuadriArrangement, Spectrum};
use glam::Vec2;

const F0: f32 = 1.0 / 16.0;

fn ring(f: f32) -> Spectrum {
    Spectrum::Ring {
        frequency: f,
        width: f / 8.0,
    }
}

fn bilobe(f: f32, orientation: f32) -> Spectrum {
    Spectrum::BiLobe {
        frequency: f,
        orientation,
        width: F0 / 8.0,
    }
}

fn quality(l: f32) -> RenormConfig {
    RenormConfig {
        diagnostics: false,
        ..RenormConfig::new(l)
    }
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

/// Mean of `field` over the pixels where `inside(x, y)`.
fn region_mean(field: &Field, inside: impl Fn(usize, usize) -> bool) -> f64 {
    let (mut s, mut n) = (0.0f64, 0usize);
    for y in 0..field.height {
        for x in 0..field.width {
            if inside(x, y) {
                s += field.get(x, y) as f64;
                n += 1;
            }
        }
    }
    s / n.max(1) as f64
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

// ---------------------------------------------------------------- Fig. 16a

#[test]
fn contrast_map_is_followed() {
    let n = 256;
    let spectrum = bilobe(F0, 0.4);
    let k = amplitude(&spectrum, n, n).unwrap();
    // A slowly varying map (period 256 px = 10 L) in [0.25, 1].
    let map = Field::from_fn(n, n, |x, y| {
        let (u, v) = (
            std::f32::consts::TAU * x as f32 / n as f32,
            std::f32::consts::TAU * y as f32 / n as f32,
        );
        0.25 + 0.75 * (0.5 + 0.5 * u.sin() * v.cos())
    });
    // Measured with the window of the stationarity scale; the expected local std of
    // `n * map` for a stationary unit `n` is `sqrt(G * map^2)` (the map varies inside the
    // window too).
    let sigma = 24.0;
    let margin = 72;
    let squared = Field {
        data: map.data.iter().map(|m| m * m).collect(),
        ..map.clone()
    };
    let expected: Vec<f32> = squared
        .gaussian_blur(sigma, Edges::Clamp)
        .data
        .into_iter()
        .map(|v| v.sqrt())
        .collect();
    let ratio_cv = |f: &Field| -> (f64, f64) {
        let s = local_std(f, sigma);
        let mut ratios = Vec::new();
        for y in margin..n - margin {
            for x in margin..n - margin {
                ratios.push((s.get(x, y) / expected[y * n + x]) as f64);
            }
        }
        let (m, sd) = mean_std(&ratios);
        // Correlation of the local std with the map, in the interior.
        let crop = |g: &Field| {
            let mut d = Vec::new();
            for y in margin..n - margin {
                for x in margin..n - margin {
                    d.push(g.get(x, y));
                }
            }
            Field::from_vec(n - 2 * margin, n - 2 * margin, d).unwrap()
        };
        (sd / m, correlation(&crop(&s), &crop(&map)).unwrap())
    };
    let (mut cv_ctl, mut cv_raw, mut corr_ctl) = (0.0, 0.0, 0.0);
    let seeds = 3;
    for seed in 1..=seeds {
        let noise = synthesize(&spectrum, n, n, seed).unwrap();
        let controlled = contrast_controlled(&noise, &k, &quality(24.0), &map).unwrap();
        let naive = apply_contrast_map(&noise, &map).unwrap();
        let (c, r) = ratio_cv(&controlled);
        let (c_raw, r_raw) = ratio_cv(&naive);
        println!(
            "seed {seed}: CV of local std / expected: normalized x map {c:.4} (corr with the map {r:.4}), raw x map {c_raw:.4} (corr {r_raw:.4})"
        );
        cv_ctl += c / seeds as f64;
        cv_raw += c_raw / seeds as f64;
        corr_ctl += r / seeds as f64;
    }
    println!("mean: normalized {cv_ctl:.4} (corr {corr_ctl:.4}), raw {cv_raw:.4}");
    assert!(
        cv_ctl < 0.05,
        "the contrast should follow the map: CV {cv_ctl}"
    );
    assert!(corr_ctl > 0.97, "local std vs map correlation {corr_ctl}");
    assert!(cv_ctl < 0.5 * cv_raw, "{cv_ctl} vs raw {cv_raw}");
    // Bad input.
    assert!(apply_contrast_map(&map, &Field::zeros(8, 8)).is_err());
}

// ---------------------------------------------------------------- Fig. 13

#[test]
fn content_constraint_keeps_the_drawing_and_stays_stationary() {
    let n = 256;
    let spectrum = ring(F0);
    let k = amplitude(&spectrum, n, n).unwrap();
    let drawing = smiley_drawing(n, 8.0);
    let band = band_pass(&drawing, &k).unwrap();
    let l = 24.0;
    for seed in 1..=2 {
        let noise = synthesize(&spectrum, n, n, seed).unwrap();
        let with_diag = RenormConfig::new(l);
        // Quality mode: the drawing survives through its part in the noise's band.
        let q = content_constraint(&drawing, &noise, 0.5, &k, &with_diag).unwrap();
        let q_corr = correlation(&q.image, &band).unwrap();
        let q_cv = q.iterations.last().unwrap().contrast_cv.unwrap();
        let alone = content_constraint(&drawing, &noise, 1.0, &k, &with_diag).unwrap();
        let alone_corr = correlation(&alone.image, &band).unwrap();
        let alone_cv = alone.iterations.last().unwrap().contrast_cv.unwrap();
        // Simple mode: the drawing's large shapes survive too (low-passed result).
        let simple = RenormConfig {
            mode: RenormMode::Simple,
            ..RenormConfig::new(l)
        };
        let s = content_constraint(&drawing, &noise, 0.5, &k, &simple).unwrap();
        let lp = gaussian_filter(&s.image, 8.0).unwrap();
        let s_corr = correlation(&lp, &drawing).unwrap();
        let alone_lp = gaussian_filter(&alone.image, 8.0).unwrap();
        let alone_lp_corr = correlation(&alone_lp, &drawing).unwrap();
        println!(
            "seed {seed}: quality w=0.5: corr with the drawing's band {q_corr:.3} (noise alone {alone_corr:.3}), contrast CV {:.4} -> {q_cv:.4} (noise alone {alone_cv:.4}); simple w=0.5: low-pass corr with the drawing {s_corr:.3} (noise alone {alone_lp_corr:.3})",
            q.initial_cv.unwrap()
        );
        assert!(q_corr > 0.25, "the drawing should show: {q_corr}");
        assert!(
            alone_corr.abs() < 0.08,
            "noise alone should not: {alone_corr}"
        );
        assert!(
            q_cv < 0.03,
            "the result's contrast should be stationary: {q_cv}"
        );
        assert!(s_corr > 0.5, "simple mode keeps the large shapes: {s_corr}");
        assert!(alone_lp_corr.abs() < 0.1);
    }
    // The interactive variant: the hook runs once per iteration and its paint shows.
    let noise = synthesize(&spectrum, n, n, 7).unwrap();
    let mut d = drawing.clone();
    d.standardize();
    let mut calls = 0;
    let painted = renormalize_interactive(&noise, &k, &quality(l), |i, im| {
        calls += 1;
        if i < 3 {
            im.standardize();
            im.data
                .iter_mut()
                .zip(&d.data)
                .for_each(|(v, &dv)| *v = 0.6 * *v + 0.4 * dv);
        }
    })
    .unwrap();
    let corr = correlation(&painted, &band).unwrap();
    println!("interactive: {calls} calls, corr with the drawing's band {corr:.3}");
    assert_eq!(calls, 5);
    assert!(corr > 0.25, "{corr}");
    assert!(content_constraint(&drawing, &noise, 1.5, &k, &quality(l)).is_err());
}

// ---------------------------------------------------------------- Fig. 16b, c

#[test]
fn dominance_map_selects_the_lobe() {
    let n = 256;
    // Left third: lobe A; right third: lobe B; smooth transition in the middle.
    let map = Field::from_fn(n, n, |x, _| smoothstep(0.4, 0.6, x as f32 / n as f32));
    let left = |x: usize, _y: usize| (n / 10..3 * n / 10).contains(&x);
    let right = |x: usize, _y: usize| (7 * n / 10..9 * n / 10).contains(&x);
    for (name, a, b) in [
        (
            "orthogonal",
            bilobe(F0, 0.3),
            bilobe(F0, 0.3 + std::f32::consts::FRAC_PI_2),
        ),
        ("aligned", bilobe(F0, 0.3), bilobe(2.0 * F0, 0.3)),
    ] {
        let out = lobe_dominance_spectra(&a, &b, &map, &quality(24.0), 3).unwrap();
        let ka = amplitude(&a, n, n).unwrap();
        let kb = amplitude(&b, n, n).unwrap();
        let ea = local_band_energy(&out, &ka, 8.0).unwrap();
        let eb = local_band_energy(&out, &kb, 8.0).unwrap();
        let (a_left, b_left) = (region_mean(&ea, left), region_mean(&eb, left));
        let (a_right, b_right) = (region_mean(&ea, right), region_mean(&eb, right));
        println!(
            "{name}: where the map is 0, energy A/B = {:.1}; where it is 1, B/A = {:.1}",
            a_left / b_left,
            b_right / a_right
        );
        assert!(
            a_left > 20.0 * b_left,
            "{name}: A should dominate on the left"
        );
        assert!(
            b_right > 20.0 * a_right,
            "{name}: B should dominate on the right"
        );
        // Both regions at the same contrast (the final renormalization).
        let s = local_std(&out, 16.0);
        let (sl, sr) = (region_mean(&s, left), region_mean(&s, right));
        println!("{name}: local std left {sl:.3}, right {sr:.3}");
        assert!((sl / sr - 1.0).abs() < 0.1);
    }
    let a = synthesize(&bilobe(F0, 0.0), n, n, 1).unwrap();
    let k = amplitude(&bilobe(F0, 0.0), n, n).unwrap();
    assert!(lobe_dominance(&a, &k, &a, &k, &Field::zeros(4, 4), &quality(24.0)).is_err());
}

// ---------------------------------------------------------------- Fig. 17

#[test]
fn separate_layer_normalization_keeps_each_share() {
    let n = 256;
    let spectrum = Spectrum::HexaLobe {
        frequencies: vec![F0, 2.0 * F0],
        orientation: 0.2,
        width: F0 / 8.0,
    };
    let mut cvs = [0.0f64; 3];
    let mut global = [0.0f64; 2];
    let seeds = 3;
    for seed in 1..=seeds {
        let layers = bilobe_layers(&spectrum, n, n, seed, 1.5).unwrap();
        assert_eq!(layers.len(), 6);
        let fine: Vec<&SpectralMask> = layers
            .iter()
            .filter(|l| l.frequency > 1.5 * F0)
            .map(|l| &l.amplitude)
            .collect();
        let coarse: Vec<&SpectralMask> = layers
            .iter()
            .filter(|l| l.frequency <= 1.5 * F0)
            .map(|l| &l.amplitude)
            .collect();
        // Binary band masks: the plain energy in each scale's band, what the normalization of
        // a layer makes stationary.
        let (kf, kc) = (
            union_amplitude(&fine).unwrap().threshold(0.01),
            union_amplitude(&coarse).unwrap().threshold(0.01),
        );
        // Window: 32 px, above both layers' stationarity scales (12 and 24 px).
        let share = |f: &Field| -> (f64, f64) {
            let ef = local_band_energy(f, &kf, 32.0).unwrap();
            let ec = local_band_energy(f, &kc, 32.0).unwrap();
            let s: Vec<f64> = ef
                .data
                .iter()
                .zip(&ec.data)
                .map(|(&a, &b)| (a / (a + b)) as f64)
                .collect();
            let (m, sd) = mean_std(&s);
            (m, sd / m)
        };
        let raw = sum_layers(&layers).unwrap();
        let together = normalize_layers_together(&layers, &quality(24.0)).unwrap();
        let separate = normalize_layers_separately(&layers, &quality(24.0)).unwrap();
        let (_, cv_raw) = share(&raw);
        let (m_tog, cv_tog) = share(&together);
        let (m_sep, cv_sep) = share(&separate);
        println!(
            "seed {seed}: CV of the fine scale's local share: raw {cv_raw:.4}, together {cv_tog:.4}, separately {cv_sep:.4}; mean share together {m_tog:.3}, separately {m_sep:.3}"
        );
        cvs[0] += cv_raw / seeds as f64;
        cvs[1] += cv_tog / seeds as f64;
        cvs[2] += cv_sep / seeds as f64;
        global[0] += m_tog / seeds as f64;
        global[1] += m_sep / seeds as f64;
        assert!((separate.std() - 1.0).abs() < 1e-3);
    }
    println!(
        "mean CV of the fine share: raw {:.4}, together {:.4}, separately {:.4}; mean share {:.3} / {:.3}",
        cvs[0], cvs[1], cvs[2], global[0], global[1]
    );
    // Normalizing together leaves the shares as they were (a common gain)...
    assert!((cvs[1] / cvs[0] - 1.0).abs() < 0.25, "{cvs:?}");
    // ...normalizing separately makes them (nearly) uniform, at the spectrum's 1/2.
    assert!(cvs[2] < 0.2 * cvs[1], "{cvs:?}");
    assert!((global[1] - 0.5).abs() < 0.05, "{global:?}");
}

// ---------------------------------------------------------------- Fig. 11

#[test]
fn normalized_spots_are_even() {
    let n = 256;
    let mut sums = [[0.0f64; 4]; 2];
    let seeds = 3;
    for seed in 1..=seeds {
        let config = SpotsConfig {
            seed,
            threshold: 1.4,
            ..SpotsConfig::default()
        };
        let s = blue_noise_spots(n, n, &config).unwrap();
        for (i, mask) in [&s.raw_spots, &s.spots].into_iter().enumerate() {
            let spots = find_spots(mask, 0.5);
            let st = spot_stats(&spots, n, n);
            let density = density_cv(&spots, n, n, 4);
            // Missed peaks: local maxima of the (band-limited) raw noise's pattern that no spot
            // covers, relative to their number.
            let maxima: Vec<_> = local_maxima(&s.raw, 4)
                .into_iter()
                .filter(|m| m.2 > 0.0)
                .collect();
            let missed = maxima
                .iter()
                .filter(|m| {
                    // Any spot pixel within 3 px of the maximum.
                    !(-3i64..=3).any(|dy| {
                        (-3i64..=3).any(|dx| {
                            let x = (m.0 as i64 + dx).rem_euclid(n as i64) as usize;
                            let y = (m.1 as i64 + dy).rem_euclid(n as i64) as usize;
                            mask.get(x, y) > 0.5
                        })
                    })
                })
                .count() as f64
                / maxima.len() as f64;
            println!(
                "seed {seed} {}: {} spots, quadrants {:?} (CV {:.3}), 4x4 density CV {density:.3}, area mean {:.1} CV {:.3}, missed peaks {:.1} %",
                if i == 0 { "raw" } else { "normalized" },
                st.count,
                st.quadrant_counts,
                st.quadrant_cv,
                st.mean_area,
                st.area_cv,
                100.0 * missed
            );
            let acc = [st.quadrant_cv, density, st.area_cv, missed];
            for (k, v) in acc.iter().enumerate() {
                sums[i][k] += v / seeds as f64;
            }
        }
    }
    let [raw, norm] = sums;
    println!(
        "mean over {seeds} seeds (quadrant CV, 4x4 density CV, area CV, missed): raw {raw:.3?}, normalized {norm:.3?}"
    );
    assert!(
        norm[0] < 0.08,
        "quadrant counts should be near uniform: {norm:?}"
    );
    assert!(
        norm[1] < 0.7 * raw[1],
        "density should be more even: {norm:?} vs {raw:?}"
    );
    assert!(
        norm[2] < 0.75 * raw[2],
        "spot sizes should vary less: {norm:?} vs {raw:?}"
    );
    assert!(
        norm[3] < 0.5 * raw[3],
        "fewer missed peaks: {norm:?} vs {raw:?}"
    );
}

#[test]
fn find_spots_counts_components_across_the_border() {
    // Two discs, one wrapping around the corner; a diagonal pair is not 4-connected.
    let n = 32;
    let mut f = Field::zeros(n, n);
    for (cx, cy) in [(10.0f32, 10.0f32), (0.0, 0.0)] {
        for y in 0..n {
            for x in 0..n {
                let dx = (x as f32 - cx + n as f32 / 2.0).rem_euclid(n as f32) - n as f32 / 2.0;
                let dy = (y as f32 - cy + n as f32 / 2.0).rem_euclid(n as f32) - n as f32 / 2.0;
                if dx * dx + dy * dy <= 9.0 {
                    f.data[y * n + x] = 1.0;
                }
            }
        }
    }
    f.data[20 * n + 20] = 1.0;
    f.data[21 * n + 21] = 1.0;
    let spots = find_spots(&f, 0.5);
    assert_eq!(spots.len(), 4);
    assert_eq!(spots[0].area, spots[2].area.max(spots[0].area));
    let corner = spots
        .iter()
        .find(|s| {
            (s.centroid - Vec2::ZERO).length() < 0.5
                || (s.centroid - Vec2::splat(n as f32)).length() < 0.5
        })
        .map(|s| s.area);
    assert_eq!(corner, Some(29), "{spots:?}");
}

// ---------------------------------------------------------------- Fig. 1f

#[test]
fn relative_heights_bring_every_maximum_to_the_same_level() {
    let n = 256;
    for (name, spectrum) in [("blue", ring(F0)), ("bi-lobe", bilobe(F0, 0.5))] {
        let raw = synthesize(&spectrum, n, n, 4).unwrap();
        let spread = |f: &Field, scale: f64| -> (f64, f64, usize) {
            let v: Vec<f64> = local_maxima(f, 4)
                .into_iter()
                .filter(|m| m.2 > 0.0)
                .map(|m| m.2 as f64 / scale)
                .collect();
            let (m, sd) = mean_std(&v);
            (m, sd, v.len())
        };
        let h = relative_height(&raw, 0.0).unwrap();
        let (m_raw, sd_raw, n_raw) = spread(&raw, raw.std());
        let (m_h, sd_h, n_h) = spread(&h, 1.0);
        let hs = relative_height(&raw, 3.0).unwrap();
        let (m_s, sd_s, _) = spread(&hs, 1.0);
        println!(
            "{name}: local maxima raw {n_raw}: {m_raw:.3} +- {sd_raw:.3} std; relative height {n_h}: {m_h:.3} +- {sd_h:.3}; smoothed envelope (3 px): {m_s:.3} +- {sd_s:.3}"
        );
        assert!(sd_raw / m_raw > 0.25, "raw maxima should vary");
        assert!(
            (m_h - 1.0).abs() < 0.05 && sd_h < 0.06,
            "{name}: {m_h} +- {sd_h}"
        );
        assert!(sd_h / m_h < 0.2 * sd_raw / m_raw);
        assert!(sd_s / m_s < 0.1);
        assert!(h.data.iter().all(|v| v.abs() <= 1.0 + 1e-3));
    }
    // The plateau profile is flat on top wherever h exceeds the level.
    let p = plateaus(0.6, 0.05);
    assert!((p(0.7) - 1.0).abs() < 1e-6 && (p(1.0) - 1.0).abs() < 1e-6);
    assert!(p(0.0) < 0.3);
}

// ---------------------------------------------------------------- Fig. 12

#[test]
fn varying_noise_follows_its_maps_and_thresholds_evenly() {
    let n = 256;
    let half = n as f32 / 2.0;
    // Orientation 0 on the left half, pi/2 on the right.
    let orient = move |x: f32, _y: f32| {
        if (x - half).abs() < n as f32 / 4.0 {
            std::f32::consts::FRAC_PI_2
        } else {
            0.0
        }
    };
    let config = VaryingConfig {
        seed: 2,
        ..VaryingConfig::default()
    };
    let v = varying_gabor(n, n, &Map::Function(&orient), &Map::Constant(F0), &config).unwrap();
    assert!(
        (v.field.std() - 1.0).abs() < 0.1,
        "unit variance: {}",
        v.field.std()
    );
    let kh = amplitude(&bilobe(F0, 0.0), n, n).unwrap();
    let kv = amplitude(&bilobe(F0, std::f32::consts::FRAC_PI_2), n, n).unwrap();
    let eh = local_band_energy(&v.field, &kh, 8.0).unwrap();
    let ev = local_band_energy(&v.field, &kv, 8.0).unwrap();
    let centre = |x: usize, _: usize| (3 * n / 8..5 * n / 8).contains(&x);
    let outer = |x: usize, _: usize| x < n / 8 || x >= 7 * n / 8;
    let (h_in, v_in) = (region_mean(&eh, centre), region_mean(&ev, centre));
    let (h_out, v_out) = (region_mean(&eh, outer), region_mean(&ev, outer));
    println!(
        "orientation map: centre vertical/horizontal energy {:.1}, outside horizontal/vertical {:.1}",
        v_in / h_in,
        h_out / v_out
    );
    assert!(v_in > 20.0 * h_in && h_out > 20.0 * v_out);

    // Frequency map: the local dominant frequency follows it.
    let grad = move |x: f32, _y: f32| F0 * (0.6 + x / n as f32);
    let fc = VaryingConfig {
        frequency_range: (0.6 * F0, 1.6 * F0),
        frequency_layers: 5,
        pattern: Pattern::Spots,
        seed: 3,
        ..VaryingConfig::default()
    };
    let s = varying_gabor(n, n, &Map::Constant(0.0), &Map::Function(&grad), &fc).unwrap();
    let low = amplitude(&ring(0.7 * F0), n, n).unwrap();
    let high = amplitude(&ring(1.5 * F0), n, n).unwrap();
    let el = local_band_energy(&s.field, &low, 8.0).unwrap();
    let eh = local_band_energy(&s.field, &high, 8.0).unwrap();
    let left = |x: usize, _: usize| (n / 16..3 * n / 16).contains(&x);
    let right = |x: usize, _: usize| (13 * n / 16..15 * n / 16).contains(&x);
    let (l_ratio, r_ratio) = (
        region_mean(&el, left) / region_mean(&eh, left),
        region_mean(&eh, right) / region_mean(&el, right),
    );
    println!("frequency map: left low/high energy {l_ratio:.1}, right high/low {r_ratio:.1}");
    assert!(l_ratio > 5.0 && r_ratio > 5.0);
    let weights: f32 = s
        .frequency_weights
        .iter()
        .map(|(_, w)| w.get(100, 50))
        .sum();
    assert!(
        (weights - 1.0).abs() < 1e-5,
        "partition of unity: {weights}"
    );

    // Reaction-diffusion: a threshold at the mean is blind to any positive gain, but the LUT's
    // smooth step is not: after total normalization the band of values near the threshold
    // (gray, blurry edges) is as narrow everywhere, and an off-centre threshold (spots) fills
    // every region alike.
    let cells = |f: &Field, pred: &dyn Fn(f32) -> bool| -> (f64, f64) {
        let q = n / 4;
        let mut fr = Vec::new();
        for cy in 0..4 {
            for cx in 0..4 {
                let mut c = 0;
                for y in cy * q..(cy + 1) * q {
                    for x in cx * q..(cx + 1) * q {
                        c += usize::from(pred(f.get(x, y)));
                    }
                }
                fr.push(c as f64 / (q * q) as f64);
            }
        }
        let (m, sd) = mean_std(&fr);
        (m, sd / m)
    };
    let unit = |f: &Field| {
        let mut f = f.clone();
        f.standardize();
        f
    };
    let rd = reaction_diffusion(&v, 0.35, 2).unwrap();
    let near = |x: f32| x.abs() < 0.25;
    let (raw_near, raw_near_cv) = cells(&unit(&v.field), &near);
    let (rd_near, rd_near_cv) = cells(&rd, &near);
    let spots_cfg = VaryingConfig {
        pattern: Pattern::Spots,
        seed: 4,
        ..VaryingConfig::default()
    };
    let sp = varying_gabor(n, n, &Map::Constant(0.0), &Map::Constant(F0), &spots_cfg).unwrap();
    let sp_rd = reaction_diffusion(&sp, 0.3, 2).unwrap();
    let high = |x: f32| x > 1.2;
    let (_, raw_fill_cv) = cells(&unit(&sp.field), &high);
    let (_, rd_fill_cv) = cells(&sp_rd, &high);
    println!(
        "reaction-diffusion: values within 0.25 std of the threshold: raw {raw_near:.3} (4x4 CV {raw_near_cv:.3}), normalized {rd_near:.3} (CV {rd_near_cv:.3}); spots above 1.2 std, 4x4 fill CV raw {raw_fill_cv:.3}, normalized {rd_fill_cv:.3}"
    );
    assert!(rd_near < 0.8 * raw_near, "{rd_near} vs {raw_near}");
    assert!(
        rd_near_cv < 0.5 * raw_near_cv,
        "{rd_near_cv} vs {raw_near_cv}"
    );
    assert!(
        rd_fill_cv < 0.5 * raw_fill_cv,
        "{rd_fill_cv} vs {raw_fill_cv}"
    );
    // Bad maps and ranges.
    let bad = VaryingConfig {
        frequency_range: (0.2, 0.1),
        ..VaryingConfig::default()
    };
    assert!(varying_gabor(8, 8, &Map::Constant(0.0), &Map::Constant(0.1), &bad).is_err());
    assert!(varying_gabor(8, 8, &Map::Constant(f32::NAN), &Map::Constant(0.1), &config).is_err());
}

#[test]
fn maps_and_resampling() {
    let f = Field::from_fn(4, 2, |x, y| (x + 10 * y) as f32);
    let r = resample(&f, 8, 4);
    assert_eq!((r.width, r.height), (8, 4));
    assert!((r.get(0, 0) - 0.0).abs() < 1e-6 && (r.get(7, 3) - 13.0).abs() < 1e-6);
    assert_eq!(resample(&f, 4, 2), f);
    let m = Map::Field(&f).render(4, 2);
    assert_eq!(m, f);
    let c = Map::Constant(2.5).render(3, 3);
    assert!(c.data.iter().all(|&v| v == 2.5));
    let g = |x: f32, y: f32| x - y;
    assert_eq!(Map::Function(&g).render(3, 2).get(2, 1), 1.0);
}

#[test]
fn quadri_lobe_spectra_split_into_bilobe_layers() {
    let s = Spectrum::QuadriLobe {
        frequency: F0,
        orientation: 0.0,
        width: F0 / 8.0,
        arrangement: QuadriArrangement::Aligned { ratio: 2.0 },
    };
    let layers = bilobe_layers(&s, 64, 64, 1, 2.0).unwrap();
    assert_eq!(layers.len(), 2);
    let w2: f32 = layers.iter().map(|l| l.weight * l.weight).sum();
    assert!((w2 - 1.0).abs() < 1e-5);
    assert!((layers[0].stationarity - 32.0).abs() < 1e-3);
    assert!((layers[1].stationarity - 16.0).abs() < 1e-3);
    assert!(bilobe_layers(&ring(F0), 64, 64, 1, 2.0).is_err());
}
