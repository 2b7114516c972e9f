//! The last image's embedding, so several prompts on one frame run the image encoder once.
//!
//! The encoder is nearly all of SAM's cost (a ViT over 1024×1024; the decoder is small), and a behaviour
//! tree asks for the infant and the quilt on the same frame. The key is the image's size and a 64-bit
//! SipHash of its pixels: hashing a 640×480 frame takes well under a millisecond next to the encoder's
//! hundreds, and with 64 bits a false hit between two different frames is not a practical risk. One entry
//! is kept: frames arrive in order and an old one is not asked about again.

use std::hash::{DefaultHasher, Hasher};

use tuck_api::RgbImage;
use tuck_onnx::ndarray::Array4;

/// Identifies an image's contents.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageKey {
    pub width: u32,
    pub height: u32,
    pub hash: u64,
}

impl ImageKey {
    pub fn of(rgb: &RgbImage) -> ImageKey {
        // DefaultHasher::new() has fixed keys: the same pixels hash the same in every process.
        let mut hasher = DefaultHasher::new();
        hasher.write(&rgb.data);
        ImageKey {
            width: rgb.width,
            height: rgb.height,
            hash: hasher.finish(),
        }
    }
}

/// One cached embedding and a count of the encoder runs that filled it.
#[derive(Default)]
pub struct EmbeddingCache {
    /// The image `embedding` belongs to; `None` while it is empty.
    key: Option<ImageKey>,
    embedding: Array4<f32>,
    encoder_runs: u64,
}

impl EmbeddingCache {
    /// The embedding for `key`: the cached one if `key` matches (`true`), else what `encode` makes
    /// (`false`), which then replaces the cached one. A failed `encode` leaves the cache as it was.
    pub fn get_or_encode<E>(
        &mut self,
        key: ImageKey,
        encode: impl FnOnce() -> Result<Array4<f32>, E>,
    ) -> Result<(&Array4<f32>, bool), E> {
        let hit = self.key == Some(key);
        if !hit {
            self.embedding = encode()?;
            self.key = Some(key);
            self.encoder_runs += 1;
        }
        Ok((&self.embedding, hit))
    }

    /// How many times the encoder has run (cache misses that succeeded).
    pub fn encoder_runs(&self) -> u64 {
        self.encoder_runs
    }

    /// Forgets the cached embedding.
    pub fn clear(&mut self) {
        self.key = None;
        self.embedding = Array4::default((0, 0, 0, 0));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(width: u32, height: u32, fill: u8) -> RgbImage {
        RgbImage {
            width,
            height,
            data: vec![fill; (width * height * 3) as usize],
        }
    }

    fn embedding(v: f32) -> Array4<f32> {
        Array4::from_elem((1, 1, 1, 1), v)
    }

    #[test]
    fn keys_tell_pixels_and_sizes_apart() {
        let a = image(4, 3, 10);
        assert_eq!(ImageKey::of(&a), ImageKey::of(&a.clone()));
        let mut b = a.clone();
        b.data[17] ^= 1;
        assert_ne!(ImageKey::of(&a), ImageKey::of(&b));
        // Same bytes, other shape.
        let c = RgbImage {
            width: 3,
            height: 4,
            data: a.data.clone(),
        };
        assert_ne!(ImageKey::of(&a), ImageKey::of(&c));
    }

    #[test]
    fn the_same_image_is_encoded_once_and_a_new_one_replaces_it() {
        let mut cache = EmbeddingCache::default();
        let (a, b) = (ImageKey::of(&image(4, 3, 1)), ImageKey::of(&image(4, 3, 2)));
        let got = |r: Result<(&Array4<f32>, bool), ()>| r.map(|(e, hit)| (e[[0, 0, 0, 0]], hit));
        assert_eq!(
            got(cache.get_or_encode(a, || Ok(embedding(1.0)))),
            Ok((1.0, false))
        );
        assert_eq!(
            got(cache.get_or_encode(a, || Ok(embedding(9.0)))),
            Ok((1.0, true))
        );
        assert_eq!(
            got(cache.get_or_encode(b, || Ok(embedding(2.0)))),
            Ok((2.0, false))
        );
        assert_eq!(
            got(cache.get_or_encode(a, || Ok(embedding(3.0)))),
            Ok((3.0, false))
        );
        assert_eq!(cache.encoder_runs(), 3);
        cache.clear();
        assert_eq!(
            got(cache.get_or_encode(a, || Ok(embedding(4.0)))),
            Ok((4.0, false))
        );
        assert_eq!(cache.encoder_runs(), 4);
    }

    #[test]
    fn a_failed_encode_keeps_the_old_entry_and_is_not_counted() {
        let mut cache = EmbeddingCache::default();
        let (a, b) = (ImageKey::of(&image(2, 2, 1)), ImageKey::of(&image(2, 2, 2)));
        cache.get_or_encode::<()>(a, || Ok(embedding(1.0))).unwrap();
        assert!(cache.get_or_encode(b, || Err("boom")).is_err());
        assert_eq!(cache.encoder_runs(), 1);
        let (e, hit) = cache.get_or_encode::<()>(a, || Ok(embedding(7.0))).unwrap();
        assert_eq!((e[[0, 0, 0, 0]], hit), (1.0, true));
    }
}
