//! tuck-npz: NumPy `.npz` files (zips of `.npy` arrays, stored uncompressed), written by the simulator's
//! dataset generation and read by the EM\*D plugin, so both speak one format with `numpy.load`.

mod read;
mod write;

pub use read::{read_npy, read_npz, NpyArray};
pub use write::{npy, write, Array, Data};
