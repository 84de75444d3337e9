//! One module per subcommand; each owns its `Args` and `run`.

pub mod canopy;
pub mod convert;
pub mod cv;
pub mod decode;
pub mod demo;
pub mod detect;
pub mod eval;
pub mod georef;
pub mod listen;
pub mod live;
pub mod orchard;
pub mod params;
pub mod project;
pub mod replay;
pub mod report;
pub mod rgbd;
pub mod simulate;
pub mod train;
pub mod yield_;
