//! One-dimensional signal helpers: smoothing, sub-sample peak refinement, percentiles.

/// Above this standard deviation (samples) the Gaussian is approximated by three box filters,
/// whose cost does not grow with the width.
const EXACT_MAX_SIGMA: f32 = 32.0;

/// Gaussian low-pass with standard deviation `sigma` samples; edges are reflected so that the
/// ends are not pulled toward zero. `sigma <= 0` (or NaN) returns the input unchanged. Up to
/// 32 samples the kernel is exact; wider, three box passes of matched variance stand for it
/// (within about 3% of the exact result), so that time and memory stay linear in the signal's
/// length for any `sigma`.
pub fn gaussian_smooth(x: &[f32], sigma: f32) -> Vec<f32> {
    if sigma.is_nan() || sigma <= 0.0 || x.len() < 3 {
        return x.to_vec();
    }
    if sigma > EXACT_MAX_SIGMA {
        return box_smooth(x, sigma);
    }
    let radius = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f32> = (-radius..=radius).map(|i| (-(i as f32).powi(2) / (2.0 * sigma * sigma)).exp()).collect();
    let norm: f32 = kernel.iter().sum();
    let n = x.len() as isize;
    let reflect = |mut i: isize| {
        // Reflect about the end samples until inside (handles kernels longer than the signal).
        loop {
            if i < 0 {
                i = -i;
            } else if i >= n {
                i = 2 * (n - 1) - i;
            } else {
                return i as usize;
            }
        }
    };
    (0..n)
        .map(|c| {
            let acc: f32 = if c >= radius && c + radius < n {
                let window = &x[(c - radius) as usize..=(c + radius) as usize];
                window.iter().zip(&kernel).map(|(v, w)| v * w).sum()
            } else {
                kernel.iter().enumerate().map(|(k, w)| w * x[reflect(c + k as isize - radius)]).sum()
            };
            acc / norm
        })
        .collect()
}

/// Three passes of box filters whose variances add up to `sigma^2` (the widths of Kovesi,
/// "Fast almost-Gaussian filtering", 2010), each over the signal reflected at its ends. The
/// reflected signal repeats with period `2 (n - 1)`, so a box sum of any width is a whole number
/// of periods plus a part of one, read off one period's prefix sums.
fn box_smooth(x: &[f32], sigma: f32) -> Vec<f32> {
    const PASSES: usize = 3;
    let n = x.len();
    // Wider than a thousand times the signal, the result is its mean to far better than 0.1%.
    let sigma = (sigma as f64).min(1000.0 * n as f64);
    let ideal = (12.0 * sigma * sigma / PASSES as f64 + 1.0).sqrt();
    let mut lower = ideal.floor() as i64;
    if lower % 2 == 0 {
        lower -= 1;
    }
    let lower = lower.max(1);
    let upper = lower + 2;
    let (wl, k) = (lower as f64, PASSES as f64);
    let m = ((12.0 * sigma * sigma - k * wl * wl - 4.0 * k * wl - 3.0 * k) / (-4.0 * wl - 4.0)).round();
    let m = m.clamp(0.0, k) as usize;
    let period = 2 * (n - 1);
    let mut signal: Vec<f64> = x.iter().map(|&v| v as f64).collect();
    let mut prefix = vec![0.0f64; period + 1];
    for pass in 0..PASSES {
        let width = if pass < m { lower } else { upper };
        let radius = (width - 1) / 2;
        for i in 0..period {
            let v = if i < n { signal[i] } else { signal[period - i] };
            prefix[i + 1] = prefix[i] + v;
        }
        let total = prefix[period];
        let p = period as i64;
        // Sum of the reflected signal over indices below `k` (any integer, negative too).
        let below = |k: i64| -> f64 {
            let q = k.div_euclid(p);
            q as f64 * total + prefix[k.rem_euclid(p) as usize]
        };
        signal = (0..n as i64).map(|i| (below(i + radius + 1) - below(i - radius)) / width as f64).collect();
    }
    signal.into_iter().map(|v| v as f32).collect()
}

/// The offset in `[-0.5, 0.5]` (samples, relative to the middle one) of the vertex of the
/// parabola through three equally spaced samples, and the value there.
pub fn parabola_vertex(y0: f32, y1: f32, y2: f32) -> (f32, f32) {
    let denom = y0 - 2.0 * y1 + y2;
    if denom.abs() < 1e-12 {
        return (0.0, y1);
    }
    let off = (0.5 * (y0 - y2) / denom).clamp(-0.5, 0.5);
    let value = y1 - 0.25 * (y0 - y2) * off;
    (off, value)
}

/// The `p`-th percentile (`p` in `[0, 1]`) by linear interpolation between the two nearest
/// ranks, ignoring non-finite values; `0` for an empty slice. Linear time (selection, no sort).
pub fn percentile(values: &[f32], p: f32) -> f32 {
    let mut v: Vec<f32> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    let pos = p.clamp(0.0, 1.0) * (v.len() - 1) as f32;
    let lo = pos.floor() as usize;
    let (_, &mut lo_value, above) = v.select_nth_unstable_by(lo, f32::total_cmp);
    let frac = pos - lo as f32;
    if frac <= 0.0 || above.is_empty() {
        return lo_value;
    }
    let hi_value = above.iter().copied().fold(f32::INFINITY, f32::min);
    lo_value + (hi_value - lo_value) * frac
}

/// The minimum of `x` over the window `[i - radius, i + radius]` (clipped to the slice) for
/// every `i`, in linear time (van Herk / Gil-Werman: block prefix and suffix minima).
pub fn sliding_min(x: &[f32], radius: usize) -> Vec<f32> {
    sliding(x, radius, f32::INFINITY, f32::min)
}

/// The maximum of `x` over the window `[i - radius, i + radius]` (clipped to the slice).
pub fn sliding_max(x: &[f32], radius: usize) -> Vec<f32> {
    sliding(x, radius, f32::NEG_INFINITY, f32::max)
}

/// Sliding `pick` (min or max, with `identity` its neutral value) over windows of `2 * radius + 1`.
fn sliding(x: &[f32], radius: usize, identity: f32, pick: impl Fn(f32, f32) -> f32 + Copy) -> Vec<f32> {
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    // A window wider than the slice covers all of it: no need to pad further.
    let radius = radius.min(n);
    let w = 2 * radius + 1;
    // Padded by `radius` on both sides so every window lies inside; blocks of `w` samples.
    let mut padded = vec![identity; n + 2 * radius];
    padded[radius..radius + n].copy_from_slice(x);
    let mut prefix = padded.clone();
    let mut suffix = padded;
    for block in prefix.chunks_mut(w) {
        for i in 1..block.len() {
            block[i] = pick(block[i - 1], block[i]);
        }
    }
    for block in suffix.chunks_mut(w) {
        for i in (0..block.len() - 1).rev() {
            block[i] = pick(block[i + 1], block[i]);
        }
    }
    // Window of padded indices [i, i + w - 1] for output i.
    (0..n).map(|i| pick(suffix[i], prefix[i + w - 1])).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parabola_finds_exact_vertex() {
        let f = |x: f32| -(x - 0.3).powi(2) + 2.0;
        let (off, v) = parabola_vertex(f(-1.0), f(0.0), f(1.0));
        assert!((off - 0.3).abs() < 1e-6 && (v - 2.0).abs() < 1e-6);
    }

    #[test]
    fn smoothing_keeps_constants() {
        let x = vec![2.0; 10];
        assert!(gaussian_smooth(&x, 2.0).iter().all(|v| (v - 2.0).abs() < 1e-6));
    }

    #[test]
    fn sliding_min_and_max_match_brute_force() {
        for n in [1, 7, 50] {
            let x: Vec<f32> = (0..n).map(|i: usize| ((i * 37) % 11) as f32 - (i as f32) * 0.1).collect();
            for r in [0, 1, 3, 60] {
                let (min, max) = (sliding_min(&x, r), sliding_max(&x, r));
                for i in 0..n {
                    let window = &x[i.saturating_sub(r)..(i + r + 1).min(n)];
                    assert_eq!(min[i], window.iter().copied().fold(f32::INFINITY, f32::min), "n {n} radius {r} at {i}");
                    assert_eq!(
                        max[i],
                        window.iter().copied().fold(f32::NEG_INFINITY, f32::max),
                        "n {n} radius {r} at {i}"
                    );
                }
            }
        }
    }

    #[test]
    fn wide_smoothing_is_close_to_the_exact_gaussian() {
        let x: Vec<f32> = (0..2000).map(|i| ((i as f32) * 0.01).sin() + 0.3 * ((i as f32) * 0.037).cos()).collect();
        let sigma = 40.0;
        let approx = gaussian_smooth(&x, sigma);
        // The exact kernel, as the narrow path computes it.
        let radius = (3.0 * sigma).ceil() as isize;
        let kernel: Vec<f32> =
            (-radius..=radius).map(|i| (-(i as f32).powi(2) / (2.0 * sigma * sigma)).exp()).collect();
        let norm: f32 = kernel.iter().sum();
        for c in (radius as usize..2000 - radius as usize).step_by(37) {
            let exact: f32 = kernel.iter().enumerate().map(|(k, w)| w * x[c + k - radius as usize]).sum::<f32>() / norm;
            assert!((approx[c] - exact).abs() < 0.03, "at {c}: {} against {exact}", approx[c]);
        }
        // Constants stay constant, ends included.
        assert!(gaussian_smooth(&[1.5; 50], 100.0).iter().all(|v| (v - 1.5).abs() < 1e-5));
    }

    #[test]
    fn any_width_costs_linear_time_and_memory() {
        // A frame time of 1e-300 s once asked for a kernel of 1e298 samples.
        let x: Vec<f32> = (0..1000).map(|i| (i % 7) as f32).collect();
        for sigma in [1e3, 1e9, 1e30, f32::INFINITY] {
            let y = gaussian_smooth(&x, sigma);
            assert_eq!(y.len(), x.len());
            assert!(y.iter().all(|v| v.is_finite() && (v - y[0]).abs() < 0.05), "sigma {sigma}");
        }
        assert_eq!(gaussian_smooth(&x, f32::NAN), x);
        assert_eq!(sliding_min(&x, usize::MAX), vec![0.0; 1000]);
    }

    #[test]
    fn percentile_of_range() {
        let v: Vec<f32> = (0..=10).map(|i| i as f32).collect();
        assert_eq!(percentile(&v, 0.5), 5.0);
        assert_eq!(percentile(&v, 0.95), 9.5);
    }
}
