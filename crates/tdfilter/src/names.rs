//! One name table per enum: the names used in scenario files, on the command line, in
//! the browser demo and in output columns.
//!
//! [`named!`] writes, from a single list of `Variant => "name", "help"` lines, the `ALL`
//! list, `name()` and `help()`, `FromStr` (an error listing the valid names), `Display`,
//! serde (`Serialize`/`Deserialize` as the name, feature `scenario`) and clap's
//! `ValueEnum` (feature `clap`, so `--help` lists the names and their help).

use crate::error::Error;

/// Parse `name` against a table; the error lists every valid name.
pub(crate) fn parse<T: Copy>(
    what: &'static str,
    name: &str,
    all: &[T],
    name_of: impl Fn(T) -> &'static str,
) -> Result<T, Error> {
    all.iter()
        .copied()
        .find(|v| name_of(*v) == name)
        .ok_or_else(|| Error::UnknownName {
            what,
            found: name.to_owned(),
            expected: all
                .iter()
                .map(|v| name_of(*v))
                .collect::<Vec<_>>()
                .join(", "),
        })
}

macro_rules! named {
    ($ty:ident, $what:literal { $($variant:ident => $name:literal, $help:literal;)* }) => {
        impl $ty {
            /// Every value, in the order of the name table.
            pub const ALL: &'static [$ty] = &[$($ty::$variant),*];

            /// The name used in scenario files, on the command line and in output.
            pub const fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name,)*
                }
            }

            /// One line of help.
            pub const fn help(self) -> &'static str {
                match self {
                    $($ty::$variant => $help,)*
                }
            }
        }

        impl ::std::str::FromStr for $ty {
            type Err = $crate::error::Error;
            fn from_str(s: &str) -> ::std::result::Result<Self, Self::Err> {
                $crate::names::parse($what, s, Self::ALL, Self::name)
            }
        }

        impl ::std::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }

        #[cfg(feature = "scenario")]
        impl ::serde::Serialize for $ty {
            fn serialize<S: ::serde::Serializer>(&self, s: S) -> ::std::result::Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        #[cfg(feature = "scenario")]
        impl<'de> ::serde::Deserialize<'de> for $ty {
            fn deserialize<D: ::serde::Deserializer<'de>>(d: D) -> ::std::result::Result<Self, D::Error> {
                let name = <::std::string::String as ::serde::Deserialize>::deserialize(d)?;
                name.parse().map_err(<D::Error as ::serde::de::Error>::custom)
            }
        }

        #[cfg(feature = "clap")]
        impl ::clap::ValueEnum for $ty {
            fn value_variants<'a>() -> &'a [Self] {
                Self::ALL
            }
            fn to_possible_value(&self) -> Option<::clap::builder::PossibleValue> {
                Some(::clap::builder::PossibleValue::new(self.name()).help(self.help()))
            }
        }
    };
}
pub(crate) use named;
