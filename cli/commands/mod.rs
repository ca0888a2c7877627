//! One module per subcommand, named as the command is (`tdfilter simulate` is
//! [`simulate`]); each has a `run(&Args)`.

pub mod compare;
pub mod extend;
pub mod filter;
pub mod fit;
pub mod forecast;
pub mod plot;
pub mod simulate;
