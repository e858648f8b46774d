//! The sensor model of one vehicle: exact, uniform (the paper's ±60) or
//! Gaussian noise, a constant bias, and dropout. Every draw comes from the
//! vehicle's own seeded stream, and every reading consumes the same number
//! of draws whatever happens, so streams never shift.

use fleet_common::rng::Rng;
use fleet_common::scenario::{NoiseKind, SensorConfig};

/// One vehicle's sensor.
#[derive(Debug, Clone)]
pub struct Sensor {
    cfg: SensorConfig,
    rng: Rng,
}

/// Stream tag of the sensor draws, per vehicle.
const SENSOR_STREAM: u64 = 0x5345_4e53_0000_0000;

impl Sensor {
    pub fn new(cfg: &SensorConfig, seed: u64, vehicle: usize) -> Self {
        Sensor {
            cfg: cfg.clone(),
            rng: Rng::new(seed, SENSOR_STREAM + vehicle as u64),
        }
    }

    /// A reading of the true value (None where the world has no reading,
    /// e.g. on land); None also on dropout.
    pub fn measure(&mut self, true_value: Option<f64>) -> Option<f64> {
        let drop_draw = self.rng.uniform();
        let noise = match self.cfg.noise {
            NoiseKind::Exact => 0.0,
            NoiseKind::Uniform => self.rng.range(-1.0, 1.0) * self.cfg.noise_level,
            NoiseKind::Gaussian => self.rng.normal() * self.cfg.noise_level,
        };
        let v = true_value?;
        if drop_draw < self.cfg.dropout {
            return None;
        }
        Some(v + noise + self.cfg.bias)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(noise: NoiseKind, level: f64, bias: f64, dropout: f64) -> SensorConfig {
        SensorConfig {
            noise,
            noise_level: level,
            bias,
            dropout,
        }
    }

    #[test]
    fn exact_and_bias() {
        let mut s = Sensor::new(&cfg(NoiseKind::Exact, 0.0, 2.5, 0.0), 1, 0);
        assert_eq!(s.measure(Some(10.0)), Some(12.5));
        assert_eq!(s.measure(None), None);
    }

    #[test]
    fn uniform_noise_bounded_and_seeded() {
        let c = cfg(NoiseKind::Uniform, 60.0, 0.0, 0.0);
        let mut a = Sensor::new(&c, 3, 1);
        let mut b = Sensor::new(&c, 3, 1);
        let mut other = Sensor::new(&c, 3, 2);
        let mut max = 0.0f64;
        let mut differs = false;
        for _ in 0..5000 {
            let x = a.measure(Some(0.0)).unwrap();
            assert_eq!(Some(x), b.measure(Some(0.0)));
            differs |= Some(x) != other.measure(Some(0.0));
            max = max.max(x.abs());
        }
        assert!(max <= 60.0 && max > 59.0, "max {max}");
        assert!(differs);
    }

    #[test]
    fn gaussian_and_dropout_rates() {
        let mut g = Sensor::new(&cfg(NoiseKind::Gaussian, 2.0, 0.0, 0.25), 5, 0);
        let n = 20000;
        let xs: Vec<Option<f64>> = (0..n).map(|_| g.measure(Some(1.0))).collect();
        let got: Vec<f64> = xs.iter().flatten().copied().collect();
        let rate = 1.0 - got.len() as f64 / n as f64;
        assert!((rate - 0.25).abs() < 0.02, "dropout {rate}");
        let mean = got.iter().sum::<f64>() / got.len() as f64;
        let sd = (got.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / got.len() as f64).sqrt();
        assert!(
            (mean - 1.0).abs() < 0.06 && (sd - 2.0).abs() < 0.06,
            "{mean} {sd}"
        );
    }
}
