//! Encoder pretraining (`train --stage encoder`, or the first stage of a run that finds no
//! encoder): frames over the training scenes with their per-cell labels, the supervised
//! loss, and the validation figures the manifest records.

use super::*;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::TensorData;
use rayon::prelude::*;
use spatial_nav::catalog::ObjectClass;
use spatial_nav::encoder::{
    normalise_features, supervision_loss, visibility_loss, TrainingEncoder,
};
use spatial_nav::metrics::roc_auc;
use spatial_nav::observe::{cell_labels, observation_chw, visibility_labels, GRID_CELLS, OBS_SIZE};
use spatial_nav::render::Frame;
use spatial_nav::rules::Pose;
use spatial_nav::world::StateId;

/// Encoder frames and their labels: RGB, per-cell class presence and depth, and for each frame
/// its scene and state (to score target visibility on validation frames).
#[derive(Default)]
struct EncoderData {
    rgb: Vec<u8>,
    cover: Vec<f32>,
    depth: Vec<f32>,
    /// Per cell and class: shows an instance visible by SAVN's rule (`visibility_labels`).
    visible: Vec<f32>,
    states: Vec<(SceneId, StateId)>,
}

/// Samples frames and their cell labels over the given scenes: half at uniform poses of the
/// start region, half at states from which one of the room's targets is visible, so that the
/// small targets the agent must recognise are common enough in the supervision.
fn encoder_dataset(
    worlds: &HashMap<SceneId, Arc<World>>,
    ids: &[SceneId],
    n: usize,
    seed: u64,
) -> EncoderData {
    let per = n.div_ceil(ids.len());
    let chunks: Vec<EncoderData> = ids
        .par_iter()
        .enumerate()
        .map(|(k, id)| {
            let w = &worlds[id];
            let mut rng = Rng::derived(seed, &[k as u64]);
            let cells = w.start_cells();
            let seeing: Vec<StateId> = (0..w.state_count() as StateId)
                .filter(|&s| !w.visible(s).is_empty())
                .collect();
            let mut frame = Frame::default();
            let mut out = EncoderData::default();
            for i in 0..per {
                let state = if i % 2 == 1 && !seeing.is_empty() {
                    seeing[rng.below(seeing.len())]
                } else {
                    let (col, row) = cells[rng.below(cells.len())];
                    let pose = Pose {
                        col,
                        row,
                        heading: rng.below(8) as u8,
                        horizon: rng.below(2) as u8,
                    };
                    w.state(pose).expect("start cells are navigable")
                };
                observation_chw(&w.scene, w.pose(state), &mut frame);
                out.rgb.extend_from_slice(&frame.rgb);
                let (c, d) = cell_labels(&w.scene, &frame);
                out.cover.extend(c);
                out.depth.extend(d);
                out.visible
                    .extend(visibility_labels(&w.scene, &frame, w.visible(state)));
                out.states.push((*id, state));
            }
            out
        })
        .collect();
    let mut all = EncoderData::default();
    for c in chunks {
        all.rgb.extend(c.rgb);
        all.cover.extend(c.cover);
        all.depth.extend(c.depth);
        all.visible.extend(c.visible);
        all.states.extend(c.states);
    }
    all
}

/// The frames `idx` of `data` as tensors: images, class presence, depth, visibility labels.
fn batch_tensors(
    data: &EncoderData,
    idx: &[usize],
    device: &Device,
) -> (Tensor<4>, Tensor<3>, Tensor<2>, Tensor<3>) {
    let px = OBS_SIZE * OBS_SIZE * 3;
    let cells = GRID_CELLS * GRID_CELLS;
    let classes = ObjectClass::count();
    let mut x = Vec::with_capacity(idx.len() * px);
    let mut c = Vec::with_capacity(idx.len() * cells * classes);
    let mut d = Vec::with_capacity(idx.len() * cells);
    let mut v = Vec::with_capacity(idx.len() * cells * classes);
    for &i in idx {
        x.extend(spatial_nav::observe::rgb_to_chw(
            &data.rgb[i * px..(i + 1) * px],
            OBS_SIZE,
        ));
        c.extend_from_slice(&data.cover[i * cells * classes..(i + 1) * cells * classes]);
        d.extend_from_slice(&data.depth[i * cells..(i + 1) * cells]);
        v.extend_from_slice(&data.visible[i * cells * classes..(i + 1) * cells * classes]);
    }
    let n = idx.len();
    (
        Tensor::from_data(TensorData::new(x, [n, 3, OBS_SIZE, OBS_SIZE]), device),
        Tensor::from_data(TensorData::new(c, [n, cells, classes]), device),
        Tensor::from_data(TensorData::new(d, [n, cells]), device),
        Tensor::from_data(TensorData::new(v, [n, cells, classes]), device),
    )
}

/// Validation figures of the encoder's supervision head: how well the most confident cell of a
/// target class tells whether that target is visible by SAVN's rule (ROC AUC in %, averaged over
/// the 18 targets of the validation frames' rooms), and the cell depth MAE in metres.
fn encoder_accuracy(
    enc: &Encoder,
    data: &EncoderData,
    worlds: &HashMap<SceneId, Arc<World>>,
    device: &Device,
) -> (f64, f64) {
    let classes = ObjectClass::count();
    let cells = GRID_CELLS * GRID_CELLS;
    let mut scored: HashMap<ObjectClass, Vec<(f32, bool)>> = HashMap::new();
    let (mut abs, mut total) = (0.0f64, 0usize);
    let idx: Vec<usize> = (0..data.states.len()).collect();
    for chunk in idx.chunks(64) {
        let (x, _, _, _) = batch_tensors(data, chunk, device);
        let (_, d) = enc.predict(x.clone());
        let best = enc
            .visibility_scores(x)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let d = d.into_data().try_to_vec::<f32>().unwrap();
        for (k, &i) in chunk.iter().enumerate() {
            let (id, state) = data.states[i];
            for &class in id.room.targets() {
                let seen = worlds[&id].sees(state, class);
                scored
                    .entry(class)
                    .or_default()
                    .push((best[k * classes + class.id()], seen));
            }
            for cell in 0..cells {
                abs += ((d[k * cells + cell] - data.depth[i * cells + cell])
                    / spatial_nav::observe::DEPTH_SCALE)
                    .abs() as f64;
                total += 1;
            }
        }
    }
    let aucs: Vec<f64> = scored.values_mut().filter_map(|v| roc_auc(v)).collect();
    (
        100.0 * aucs.iter().sum::<f64>() / aucs.len().max(1) as f64,
        abs / total as f64,
    )
}

/// Frames per Adam step.
const ENCODER_BATCH: usize = 32;
/// Adam's rate in every epoch but the last, and in the last. (Measured before the batch norms: a
/// cosine decay over fresh frames reached a probe AUC of 0.867 where this schedule over the same
/// number of repeated frames reached 0.903.)
const ENCODER_LR: f64 = 1e-3;
const ENCODER_LAST_EPOCH_LR: f64 = 3e-4;
/// Seed of the order in which each epoch visits its frames.
const ENCODER_SHUFFLE_SEED: u64 = 13;
/// Seeds of the poses drawn for the training frames (epoch e draws with `TRAIN_FRAMES_SEED` +
/// e) and for the validation frames.
const TRAIN_FRAMES_SEED: u64 = 11;
const VALIDATION_FRAMES_SEED: u64 = 12;
/// Frames rendered in the validation scenes to report the encoder's figures on.
const VALIDATION_FRAMES: usize = 2000;

/// Pretrains the encoder on `args.encoder_epochs` epochs of `args.encoder_frames` frames each,
/// every epoch fresh frames at newly drawn poses (rendering a frame costs a small part of a step
/// on it, so no frame needs to be seen twice and memory holds one epoch), then freezes it with
/// its batch norms folded into the convs. Returns it with its validation target-visibility AUC
/// (%) and depth MAE (m).
pub(crate) fn pretrain_encoder(
    args: &Args,
    worlds: &HashMap<SceneId, Arc<World>>,
    ids: &[SceneId],
    device: &Device,
) -> Result<(Encoder, f64, f64), String> {
    let t = Instant::now();
    let val_ids = SceneId::all_in(Split::Val);
    let val = encoder_dataset(worlds, &val_ids, VALIDATION_FRAMES, VALIDATION_FRAMES_SEED);
    let ad = device.clone().autodiff();
    let mut enc = TrainingEncoder::new(&ad);
    let mut optim = AdamConfig::new().init();
    let batch = ENCODER_BATCH;
    let mut rng = Rng::new(ENCODER_SHUFFLE_SEED);
    let per_epoch = args.encoder_frames.div_ceil(ids.len()) * ids.len();
    let steps = args.encoder_epochs * per_epoch.div_ceil(batch);
    eprintln!(
        "encoder: {} epochs of {per_epoch} fresh training frames, {} validation frames",
        args.encoder_epochs,
        val.states.len()
    );
    let b = spatial_nav::cli::progress_bar(
        steps as u64,
        "encoder [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta} {msg}",
    );
    let mut train = EncoderData::default();
    for epoch in 0..args.encoder_epochs {
        train = encoder_dataset(
            worlds,
            ids,
            args.encoder_frames,
            TRAIN_FRAMES_SEED + epoch as u64,
        );
        let mut order: Vec<usize> = (0..train.states.len()).collect();
        rng.shuffle(&mut order);
        let mut epoch_loss = (0.0f64, 0usize);
        let lr = if epoch + 1 == args.encoder_epochs {
            ENCODER_LAST_EPOCH_LR
        } else {
            ENCODER_LR
        };
        for chunk in order.chunks(batch) {
            let (x, c, d, v) = batch_tensors(&train, chunk, &ad);
            let (logits, pd, pv) = enc.predict_all(x);
            let mut loss = supervision_loss(logits, pd, c, d);
            if let Some(pv) = pv {
                loss = loss + visibility_loss(pv, v);
            }
            let lv = loss.clone().into_data().try_to_vec::<f32>().unwrap()[0];
            let grads = GradientsParams::from_grads(loss.backward(), &enc);
            enc = optim.step(lr, enc, grads);
            b.inc(1);
            b.set_message(format!("loss {lv:.4}"));
            epoch_loss = (epoch_loss.0 + lv as f64, epoch_loss.1 + 1);
        }
        eprintln!(
            "encoder epoch {}: mean loss {:.4} ({:.0} s)",
            epoch + 1,
            epoch_loss.0 / epoch_loss.1 as f64,
            t.elapsed().as_secs_f64()
        );
    }
    b.finish_and_clear();
    let frozen = enc.valid().folded();
    let (acc, mae) = encoder_accuracy(&frozen, &val, worlds, device);
    // Unit-RMS features for the policies (predictions unchanged), from 2,000 training frames.
    let k = train.states.len().min(2000);
    let px = OBS_SIZE * OBS_SIZE * 3;
    let chw: Vec<f32> = (0..k)
        .flat_map(|i| spatial_nav::observe::rgb_to_chw(&train.rgb[i * px..(i + 1) * px], OBS_SIZE))
        .collect();
    let frozen = normalise_features(frozen, &chw, k, device);
    eprintln!("encoder: trained in {:.1}s", t.elapsed().as_secs_f64());
    Ok((frozen, acc, mae))
}
