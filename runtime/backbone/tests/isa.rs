//! `set_tract_isa("-avx512f")` (the fastest setting on the AMD EPYC benchmark machine) keeps
//! tract within the reference tolerance. Its own test binary: the knob is process-wide and
//! read once, before the first model is loaded.

mod common;

use cotrate_backbone::npy::read_npy;
use cotrate_backbone::{set_tract_isa, Backbone, BackboneOptions};

#[test]
fn avx2_kernels_match_the_reference() {
    set_tract_isa("-avx512f").unwrap();
    let input = read_npy(&common::models_dir().join("tiny_dinov3_ref_input.npy")).unwrap();
    let reference = read_npy(&common::models_dir().join("tiny_dinov3_ref_output.npy")).unwrap();
    let options = BackboneOptions {
        input_size: Some((64, 96)),
        ..Default::default()
    };
    let mut backbone = Backbone::load(&common::tiny_model(), &options).unwrap();
    let mut tokens = vec![0.0; backbone.tokens_len()];
    backbone.run_tokens(&input.data, &mut tokens).unwrap();
    let (max_abs, rel_l2) = common::diff(&tokens, &reference.data);
    println!("tiny model, TRACT_CPU_ISA=-avx512f: max abs {max_abs:.3e}, relL2 {rel_l2:.3e}");
    assert!(rel_l2 < 1e-5, "relL2 {rel_l2:.3e}");
}
