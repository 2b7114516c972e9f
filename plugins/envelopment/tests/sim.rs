//! On simulator frames: a limb lying on the quilt is mostly enclosed by the quilt's hull; an arm beside the
//! chest, above a quilt kicked down to the belly, is not.

use tuck_api::{Backend, BackendOptions, Mask, Value};
use tuck_envelopment::{envelopment, mask_hull};
use tuck_sim::SimBackend;

fn masks(scenario: &str, seed: u64) -> std::collections::BTreeMap<String, Value> {
    let mut b = SimBackend::new(&BackendOptions {
        scenario: Some(scenario.into()),
        seed,
        settings: Default::default(),
    })
    .unwrap();
    b.observe().unwrap().ground_truth
}

fn mask<'a>(truth: &'a std::collections::BTreeMap<String, Value>, key: &str) -> &'a Mask {
    match truth.get(key) {
        Some(Value::Mask(m)) => m,
        other => panic!("{key}: {other:?}"),
    }
}

#[test]
fn a_foot_on_the_quilt_is_enveloped_and_an_arm_above_it_is_not() {
    let truth = masks("right_foot", 2);
    let quilt = mask_hull(mask(&truth, "mask/quilt"));
    let foot = envelopment(&mask_hull(mask(&truth, "mask/right_foot")), &quilt);
    assert!(foot > 0.8, "right foot on the quilt: {foot}");

    let truth = masks("none", 2);
    let quilt = mask_hull(mask(&truth, "mask/quilt"));
    let arm = envelopment(&mask_hull(mask(&truth, "mask/left_upper_arm")), &quilt);
    assert!(arm < 0.5, "upper arm above a quilt kicked down: {arm}");
}
