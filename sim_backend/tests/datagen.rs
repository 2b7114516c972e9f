//! Dataset shards: the right arrays, consistent augmentation, and resumable generation.

use tuck_sim::cloth::ClothParams;
use tuck_sim::datagen::{run, Config};

#[test]
fn shards_are_made_once_and_a_missing_one_is_remade_identically() {
    let out = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("datagen");
    let _ = std::fs::remove_dir_all(&out);
    let config = Config {
        out: out.clone(),
        random: 64,
        final_covering: 16,
        seed: 9,
        episodes_per_shard: 1,
        workers: 2,
        cloth: ClothParams {
            n: 20,
            ..ClothParams::default()
        },
        part: None,
    };
    let first = run(&config).unwrap();
    assert_eq!(
        first.shards_made,
        2 + 2,
        "64 random = 2 shards of 1 episode × 4 × 8; 16 final = 2 shards of 8"
    );
    assert!(first.transitions_made >= 64 + 8, "{first:?}");
    let shard = out.join("random_00001.npz");
    let bytes = std::fs::read(&shard).unwrap();
    let again = run(&config).unwrap();
    assert_eq!(
        (again.shards_made, again.shards_kept),
        (0, 4),
        "a rerun keeps finished shards"
    );
    std::fs::remove_file(&shard).unwrap();
    let resumed = run(&config).unwrap();
    assert_eq!((resumed.shards_made, resumed.shards_kept), (1, 3));
    assert_eq!(
        std::fs::read(&shard).unwrap(),
        bytes,
        "deterministic from the seed"
    );
    let manifest = std::fs::read_to_string(out.join("dataset.json")).unwrap();
    assert!(
        manifest.contains("\"seed\": 9") && manifest.contains("\"infant\": true"),
        "{manifest}"
    );
}

#[test]
fn two_parts_make_the_whole_dataset_between_them_byte_for_byte() {
    let root = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("datagen_parts");
    let _ = std::fs::remove_dir_all(&root);
    let config = |out: &str, part| Config {
        out: root.join(out),
        random: 64,
        final_covering: 16,
        seed: 9,
        episodes_per_shard: 1,
        workers: 2,
        cloth: ClothParams {
            n: 20,
            ..ClothParams::default()
        },
        part,
    };
    let whole = run(&config("whole", None)).unwrap();
    let a = run(&config("a", Some((0, 2)))).unwrap();
    let b = run(&config("b", Some((1, 2)))).unwrap();
    assert_eq!(a.shards_made + b.shards_made, whole.shards_made);
    assert_eq!((a.shards_made, b.shards_made), (2, 2));
    for name in [
        "random_00000.npz",
        "random_00001.npz",
        "final_00000.npz",
        "final_00001.npz",
    ] {
        let part = [root.join("a").join(name), root.join("b").join(name)]
            .into_iter()
            .filter(|p| p.exists())
            .collect::<Vec<_>>();
        assert_eq!(part.len(), 1, "{name} in exactly one part");
        assert_eq!(
            std::fs::read(&part[0]).unwrap(),
            std::fs::read(root.join("whole").join(name)).unwrap(),
            "{name}"
        );
    }
}
