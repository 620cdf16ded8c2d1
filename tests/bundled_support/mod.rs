//! The bundled avatar and its generator, loaded once per test binary.
#![allow(dead_code)]

use std::path::Path;
use std::sync::OnceLock;

use yanimoji::avatar::Avatar;
use yanimoji::face::Generator;

/// `avatars/yanimoji-head.glb`.
pub fn avatar() -> &'static Avatar {
    static AVATAR: OnceLock<Avatar> = OnceLock::new();
    AVATAR.get_or_init(|| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("avatars/yanimoji-head.glb");
        yanimoji::avatar::load(&path).expect("the bundled avatar loads")
    })
}

/// The generator over the bundled avatar.
pub fn generator() -> &'static Generator {
    static GENERATOR: OnceLock<Generator> = OnceLock::new();
    GENERATOR.get_or_init(|| Generator::from_avatar(avatar()).expect("the bundled avatar has anchors"))
}
