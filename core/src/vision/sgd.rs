//! SGD with momentum and weight decay for the visual head (paper, "Experimental Settings":
//! "SGD with momentum 0.9 and weight decay 1e-4"), PyTorch's formulation:
//! `v = momentum v + (g + wd w)`, `w -= lr v`.

/// The momentum buffer of one flat parameter vector.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sgd {
    velocity: Vec<f32>,
    momentum: f32,
    weight_decay: f32,
}

impl Sgd {
    pub fn new(len: usize, momentum: f32, weight_decay: f32) -> Sgd {
        Sgd {
            velocity: vec![0.0; len],
            momentum,
            weight_decay,
        }
    }

    /// One update of `params` with `grad`.
    pub fn step(&mut self, params: &mut [f32], grad: &[f32], lr: f32) {
        for ((w, g), v) in params.iter_mut().zip(grad).zip(&mut self.velocity) {
            *v = self.momentum * *v + g + self.weight_decay * *w;
            *w -= lr * *v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vision_sgd_follows_the_pytorch_update() {
        let mut sgd = Sgd::new(1, 0.9, 0.1);
        let mut w = [1.0f32];
        sgd.step(&mut w, &[2.0], 0.5);
        // v = 2 + 0.1 = 2.1, w = 1 - 1.05.
        assert!((w[0] + 0.05).abs() < 1e-6);
        sgd.step(&mut w, &[0.0], 0.5);
        // v = 0.9 * 2.1 + 0.1 * -0.05 = 1.885, w = -0.05 - 0.9425.
        assert!((w[0] + 0.9925).abs() < 1e-6);
    }
}
