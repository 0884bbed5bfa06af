//! Prints the optimised plan's nodes of one operator kind with their input facts, to see why
//! tract picked a slow path: `inspect_plan MODEL.onnx Mul 224 [t]` (`t`: with the
//! transformers rewrite). This is how the broadcasting RoPE `Mul` of BENCHMARKS.md was found.
use cotrate_backbone::{Backbone, BackboneOptions};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let (model, op, size) = (&args[1], &args[2], args[3].parse::<usize>()?);
    let transformers = args.get(4).is_some_and(|a| a == "t");
    let options = BackboneOptions {
        input_size: Some((size, size)),
        transformers,
        ..Default::default()
    };
    let backbone = Backbone::load(model.as_ref(), &options)?;
    let plan_model = backbone.plan().model();
    for node in plan_model.nodes() {
        if node.op().name() == op.as_str() {
            let facts: Vec<String> = node
                .inputs
                .iter()
                .map(|i| format!("{:?}", plan_model.outlet_fact(*i).unwrap()))
                .collect();
            println!("{} {:?}\n   <- {}", node.name, node.op(), facts.join(" | "));
        }
    }
    Ok(())
}
