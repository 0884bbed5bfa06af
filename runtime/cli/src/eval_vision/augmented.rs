//! Augmented copies of the training keyframes (paper, "Experimental Settings": training
//! augmentations; `vision.augment_copies`): each keyframe's camera image is read back from
//! the training log, augmented ([`ImageAugment`]) and run through the backbone; the copy
//! keeps the keyframe's labels, mirrored when the image was flipped.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use cotrate_adapters::bulk_reader::{BulkKind, BulkReader};
use cotrate_adapters::cdr;
use cotrate_adapters::image_decode::{decode_image, Rgb8Frame};
use cotrate_adapters::ros2_msgs::sensor_msgs::Image;
use cotrate_backbone::Backbone;
use cotrate_core::vision::augment::{flip_patch_rows, ImageAugment};

use super::TrainFrame;
use cotrate_runtime::RuntimeError;

/// Fills `augmented` of every frame with `copies` augmented copies (draws seeded by `seed`
/// and the frame's index); frames whose image is not in `log` get none.
pub fn augment_frames(
    log: &Path,
    image_topic: &str,
    backbone: &mut Backbone,
    frames: &mut [TrainFrame],
    copies: usize,
    strength: f32,
    seed: u64,
) -> Result<usize, RuntimeError> {
    if copies == 0 || frames.is_empty() {
        return Ok(0);
    }
    let (_, gw) = backbone.grid();
    let dim = backbone.dim();
    let stamps: Vec<i64> = frames.iter().map(|f| ms(f.frame.stamp)).collect();
    let mut reader = BulkReader::open(log, &[(image_topic.to_string(), BulkKind::Image)])?;
    let mut rgb = Rgb8Frame::default();
    let mut out = Vec::new();
    let mut aug: Option<ImageAugment> = None;
    let mut done = 0;
    while let Some(m) = reader.next()? {
        let msg: Image = cdr::decode(m.payload, "sensor_msgs/msg/Image")?;
        let stamp = i64::from(msg.header.stamp.sec) * 1000
            + i64::from(msg.header.stamp.nanosec / 1_000_000);
        let hits: Vec<usize> = (0..frames.len())
            .filter(|&i| (stamps[i] - stamp).abs() <= 1 && frames[i].augmented.is_empty())
            .collect();
        if hits.is_empty() {
            continue;
        }
        decode_image(&msg, &mut rgb)?;
        if aug
            .as_ref()
            .is_none_or(|a| a.size() != [rgb.width, rgb.height])
        {
            aug = Some(ImageAugment::with_strength(
                rgb.width, rgb.height, strength,
            )?);
            out = vec![0u8; rgb.rgb.len()];
        }
        let a = aug.as_mut().expect("made above");
        for i in hits {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (0xA06u64 << 32) ^ i as u64);
            for _ in 0..copies {
                let draw = a.apply(&rgb.rgb, &mut out, &mut rng)?;
                let mut copy = frames[i].frame.clone();
                backbone.features_rgb8(rgb.width, rgb.height, &out, &mut copy.features)?;
                if draw.flipped {
                    flip_patch_rows(&mut copy.t_v, gw, 1);
                    flip_patch_rows(&mut copy.footprint, gw, 1);
                    flip_patch_rows(&mut copy.terrain, gw, 1);
                }
                debug_assert_eq!(copy.features.len() % dim, 0);
                frames[i].augmented.push(copy);
            }
            done += 1;
        }
    }
    Ok(done)
}

fn ms(stamp: f64) -> i64 {
    (stamp * 1000.0).round() as i64
}
