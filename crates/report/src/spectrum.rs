//! The frequency view of a run: the amplitude spectrum of a series sampled on the control
//! period, and the natural frequencies of the flexible link's modes to mark on it.

use flexhil_scenario::config::Scenario;

/// A one-sided amplitude spectrum: at each frequency the amplitude of the sinusoid there, in
/// the series' own unit (a sine of amplitude `a` on a bin reads `a`, Hann-windowed).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Spectrum {
    /// Frequencies, Hz, from the resolution `1 / T` up to the Nyquist frequency.
    pub f_hz: Vec<f64>,
    /// Amplitudes, the series' unit.
    pub amplitude: Vec<f64>,
}

impl Spectrum {
    /// The frequency of the largest amplitude within `lo..=hi` Hz.
    pub fn peak_hz(&self, lo: f64, hi: f64) -> Option<f64> {
        self.f_hz
            .iter()
            .zip(&self.amplitude)
            .filter(|(f, a)| (lo..=hi).contains(*f) && a.is_finite())
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(f, _)| *f)
    }
}

/// The amplitude spectrum of `y` (sampled every `period_s`) over its samples from `from_s`
/// on (`t_s` their times): the mean and the linear trend removed (a slow drift is no
/// frequency of the loop), a Hann window, zero-padded to a power of two. `None` with fewer
/// than 16 finite samples.
pub fn amplitude(t_s: &[f64], y: &[f64], from_s: f64, period_s: f64) -> Option<Spectrum> {
    let v: Vec<f64> = t_s
        .iter()
        .zip(y)
        .filter(|(t, _)| **t >= from_s)
        .map(|(_, y)| *y)
        .collect();
    if v.len() < 16 || v.iter().any(|x| !x.is_finite()) || period_s.is_nan() || period_s <= 0.0 {
        return None;
    }
    let n = v.len();
    let d = detrended(&v);
    let size = n.next_power_of_two();
    let mut re = vec![0.0; size];
    let mut im = vec![0.0; size];
    let mut gain = 0.0;
    for (i, x) in d.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / (n - 1) as f64).cos();
        re[i] = x * w;
        gain += w;
    }
    fft(&mut re, &mut im);
    let df = 1.0 / (size as f64 * period_s);
    let (f_hz, amplitude) = (1..size / 2)
        .map(|k| (k as f64 * df, 2.0 * re[k].hypot(im[k]) / gain))
        .unzip();
    Some(Spectrum { f_hz, amplitude })
}

/// `v` less its least-squares line.
fn detrended(v: &[f64]) -> Vec<f64> {
    let n = v.len() as f64;
    let mx = (n - 1.0) / 2.0;
    let my = v.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, y) in v.iter().enumerate() {
        let dx = i as f64 - mx;
        sxy += dx * (y - my);
        sxx += dx * dx;
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    v.iter()
        .enumerate()
        .map(|(i, y)| y - my - slope * (i as f64 - mx))
        .collect()
}

/// In-place radix-2 FFT (`re.len()` a power of two).
fn fft(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let ang = -2.0 * std::f64::consts::PI / len as f64;
        for start in (0..n).step_by(len) {
            for k in 0..len / 2 {
                let (s, c) = (ang * k as f64).sin_cos();
                let (a, b) = (start + k, start + k + len / 2);
                let (xr, xi) = (re[b] * c - im[b] * s, re[b] * s + im[b] * c);
                re[b] = re[a] - xr;
                im[b] = im[a] - xi;
                re[a] += xr;
                im[a] += xi;
            }
        }
        len <<= 1;
    }
}

/// The natural frequencies of the flexible link's modes in the scenario, Hz: the clamped
/// beam with its tip mass (`docs/plant-model.md`, "Mode shapes"), lowest first.
pub fn mode_frequencies_hz(s: &Scenario) -> Vec<f64> {
    let spec = flexhil_scenario::arm::plant_spec(s);
    flexhil_plant::modes::BeamModes::new(&spec.arm.beam, spec.arm.modes)
        .map(|m| {
            m.omega_rad_per_s
                .iter()
                .map(|w| w / (2.0 * std::f64::consts::PI))
                .collect()
        })
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sine_reads_its_frequency_and_amplitude() {
        let period = 1e-3;
        let t: Vec<f64> = (0..8192).map(|i| i as f64 * period).collect();
        // 2.5 Hz of 3e-6 on a drift and an offset, and 42 Hz of 1e-7
        let y: Vec<f64> = t
            .iter()
            .map(|t| {
                1.0 + 0.1 * t
                    + 3e-6 * (2.0 * std::f64::consts::PI * 2.5 * t).sin()
                    + 1e-7 * (2.0 * std::f64::consts::PI * 42.0 * t).sin()
            })
            .collect();
        let s = amplitude(&t, &y, 0.0, period).unwrap();
        let df = s.f_hz[0];
        let p = s.peak_hz(0.5, 10.0).unwrap();
        assert!((p - 2.5).abs() <= df, "{p} Hz");
        let q = s.peak_hz(20.0, 100.0).unwrap();
        assert!((q - 42.0).abs() <= df, "{q} Hz");
        let a = s
            .amplitude
            .iter()
            .zip(&s.f_hz)
            .filter(|(_, f)| (**f - 2.5).abs() <= df)
            .map(|(a, _)| *a)
            .fold(0.0, f64::max);
        // a Hann window's scalloping loses at most 15 % between bins
        assert!((a - 3e-6).abs() < 0.16 * 3e-6, "amplitude {a}");
        assert!(amplitude(&t[..10], &y[..10], 0.0, period).is_none());
    }

    #[test]
    fn the_default_beam_has_its_golden_modes() {
        let s = Scenario::from_toml_str(flexhil_scenario::config::DEFAULT_TOML, "default").unwrap();
        let f = mode_frequencies_hz(&s);
        assert!((f[0] - 2.54).abs() < 0.01, "{f:?}");
        assert!((f[1] - 42.0).abs() < 0.1, "{f:?}");
    }
}
