//! A dense network whose widths are known at compile time.

use super::dense::Fixed;
use super::{Mlp, MlpError};
use crate::Scalar;
use crate::slots::{Slot, Weights};

/// An [`Mlp`] with `IN` inputs, hidden layers of `HIDDEN` units each and
/// `OUT` outputs, the widths fixed at compile time: the same network (the
/// same weights, names, initial weights, scalings and serde form as the
/// [`Mlp`] it wraps) evaluated with its layers in arrays, so the compiler
/// unrolls every row and nothing is sized or cleared at run time.
///
/// Use it where the shape is known when the program is written (the paper's
/// network is `FixedMlp<9, 10, 2>`); [`Mlp`] is the variant whose shape is
/// chosen at run time. Both run the same layer arithmetic and give bitwise
/// the same outputs.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Mlp", into = "Mlp")]
pub struct FixedMlp<const IN: usize, const HIDDEN: usize, const OUT: usize> {
    net: Mlp,
}

impl<const IN: usize, const HIDDEN: usize, const OUT: usize> FixedMlp<IN, HIDDEN, OUT> {
    /// `net` with its widths checked against `IN`, `HIDDEN` and `OUT`: it
    /// needs at least one hidden layer, and every hidden layer `HIDDEN` units.
    pub fn new(net: Mlp) -> Result<Self, MlpError> {
        let sizes = net.sizes();
        let hidden = &sizes[1..sizes.len() - 1];
        if sizes[0] != IN
            || sizes[sizes.len() - 1] != OUT
            || hidden.is_empty()
            || hidden.iter().any(|&h| h != HIDDEN)
        {
            return Err(MlpError(format!(
                "a FixedMlp<{IN}, {HIDDEN}, {OUT}> needs layer sizes {IN}, then one or more of {HIDDEN}, then {OUT}; got {sizes:?}"
            )));
        }
        Ok(FixedMlp { net })
    }

    /// The network, as an [`Mlp`].
    pub fn network(&self) -> &Mlp {
        &self.net
    }
}

impl<const IN: usize, const HIDDEN: usize, const OUT: usize> TryFrom<Mlp>
    for FixedMlp<IN, HIDDEN, OUT>
{
    type Error = MlpError;
    fn try_from(net: Mlp) -> Result<Self, MlpError> {
        FixedMlp::new(net)
    }
}

impl<const IN: usize, const HIDDEN: usize, const OUT: usize> From<FixedMlp<IN, HIDDEN, OUT>>
    for Mlp
{
    fn from(net: FixedMlp<IN, HIDDEN, OUT>) -> Mlp {
        net.net
    }
}

impl<const IN: usize, const HIDDEN: usize, const OUT: usize> Slot for FixedMlp<IN, HIDDEN, OUT> {
    fn n_inputs(&self) -> usize {
        IN
    }

    fn n_outputs(&self) -> usize {
        OUT
    }

    fn n_weights(&self) -> usize {
        self.net.n_weights()
    }

    fn needs_physics(&self) -> bool {
        false
    }

    #[inline]
    fn eval<T: Scalar, W: Weights<T>>(&self, inputs: &[T], weights: W, outputs: &mut [T]) {
        // As arrays, so that the compiler knows the lengths (a slot is
        // always called with its own counts).
        let inputs: &[T; IN] = inputs.try_into().expect("IN inputs");
        let outputs: &mut [T; OUT] = outputs.try_into().expect("OUT outputs");
        self.net
            .forward::<T, W, Fixed<T, IN>, Fixed<T, HIDDEN>>(inputs, weights, outputs);
    }

    fn weight_names(&self, slot: &str) -> Vec<String> {
        self.net.weight_names(slot)
    }
    fn absorb_input_map(
        &self,
        weights: &mut [f64],
        from: (&[f64], &[f64]),
        to: (&[f64], &[f64]),
    ) -> bool {
        self.net.absorb_input_map(weights, from, to)
    }
    fn remap_inputs(&self, weights: &mut [f64], offset: &[f64], scale: &[f64]) -> bool {
        self.net.remap_inputs(weights, offset, scale)
    }

    fn initial_weights(&self) -> Vec<f64> {
        self.net.initial_weights()
    }

    /// The [`Mlp`]'s backpropagation with its layers in arrays, so that the
    /// compiler knows every width: bitwise the [`Mlp`]'s adjoints.
    #[inline]
    fn vjp(
        &self,
        inputs: &[f64],
        weights: &[f64],
        outputs_bar: &[f64],
        inputs_bar: &mut [f64],
        weights_bar: &mut [f64],
    ) {
        self.net
            .backprop::<Fixed<f64, IN>, Fixed<f64, HIDDEN>, Fixed<f64, OUT>>(
                inputs,
                weights,
                outputs_bar,
                inputs_bar,
                weights_bar,
            );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ann::{Activation, Scaling};

    fn net(sizes: &[usize]) -> Mlp {
        let acts = vec![Activation::Tanh; sizes.len() - 1];
        Mlp::new(sizes, &acts).unwrap().with_seed(3)
    }

    #[test]
    fn only_the_matching_shape_is_taken() {
        assert!(FixedMlp::<9, 10, 2>::new(net(&[9, 10, 10, 2])).is_ok());
        assert!(FixedMlp::<9, 10, 2>::new(net(&[9, 10, 2])).is_ok());
        for sizes in [
            &[8, 10, 10, 2][..],
            &[9, 10, 11, 2],
            &[9, 10, 10, 3],
            &[9, 2],
        ] {
            let err = FixedMlp::<9, 10, 2>::new(net(sizes)).unwrap_err();
            assert!(err.to_string().contains(&format!("got {sizes:?}")), "{err}");
        }
    }

    #[test]
    fn backpropagation_is_the_mlps_bit_for_bit() {
        let scaling = |n: usize| Scaling {
            offset: (0..n).map(|i| 0.3 * i as f64 - 0.2).collect(),
            scale: (0..n).map(|i| 0.5 + 0.25 * i as f64).collect(),
        };
        let relu = |layers: usize| {
            let mut acts = vec![Activation::Relu; layers];
            acts[layers - 1] = Activation::Identity;
            acts
        };
        let cases = [
            net(&[3, 4, 2]),
            net(&[3, 4, 4, 4, 2])
                .with_input_scaling(scaling(3))
                .unwrap()
                .with_output_scaling(scaling(2))
                .unwrap(),
            Mlp::new(&[3, 4, 4, 2], &relu(3)).unwrap().with_seed(5),
        ];
        for mlp in cases {
            let fixed = FixedMlp::<3, 4, 2>::new(mlp.clone()).unwrap();
            let w: Vec<f64> = mlp
                .initial_weights()
                .iter()
                .enumerate()
                .map(|(i, w)| w + 0.01 * (i % 7) as f64)
                .collect();
            let (x, y_bar) = ([0.4, -1.3, 2.0], [0.7, -1.1]);
            let run = |slot: &dyn Fn(&mut [f64], &mut [f64])| {
                let (mut x_bar, mut w_bar) = (vec![0.5; 3], vec![0.25; w.len()]);
                slot(&mut x_bar, &mut w_bar);
                (x_bar, w_bar)
            };
            let by_mlp = run(&|xb, wb| mlp.vjp(&x, &w, &y_bar, xb, wb));
            let by_fixed = run(&|xb, wb| fixed.vjp(&x, &w, &y_bar, xb, wb));
            assert_eq!(by_fixed, by_mlp, "{:?}", mlp.sizes());
            assert!(by_mlp.1.iter().any(|&g| g != 0.25), "adjoints are added");
        }
    }

    #[test]
    fn it_is_the_wrapped_network_in_names_weights_and_serde_form() {
        let mlp = net(&[3, 4, 4, 2])
            .with_input_scaling(Scaling {
                offset: vec![1.0, 2.0, 3.0],
                scale: vec![0.5, 0.25, 2.0],
            })
            .unwrap();
        let fixed = FixedMlp::<3, 4, 2>::new(mlp.clone()).unwrap();
        assert_eq!(fixed.weight_names("s"), mlp.weight_names("s"));
        assert_eq!(fixed.initial_weights(), mlp.initial_weights());
        assert_eq!(
            (fixed.n_inputs(), fixed.n_outputs(), fixed.n_weights()),
            (3, 2, mlp.n_weights())
        );
        let json = serde_json::to_string(&fixed).unwrap();
        assert_eq!(json, serde_json::to_string(&mlp).unwrap());
        let back: FixedMlp<3, 4, 2> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, fixed);
        let wrong = serde_json::from_str::<FixedMlp<3, 5, 2>>(&json).unwrap_err();
        assert!(wrong.to_string().contains("FixedMlp<3, 5, 2>"), "{wrong}");
    }
}
