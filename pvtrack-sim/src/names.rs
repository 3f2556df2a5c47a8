//! Command-line names for the simulator's fieldless enums.

/// Gives the fieldless enum `$ty` its names, variant by variant: the consts
/// `ALL` and `NAMES` (in the order given), `from_name` (any other name is
/// [`crate::SimError::BadParameter`] naming `$param` and the known names),
/// `name`, and `FromStr` and `Display` by name. `$noun` names the thing in
/// the error message.
macro_rules! named_kinds {
    ($ty:ident, $param:literal, $noun:literal, [$($variant:ident => $name:literal),+ $(,)?]) => {
        impl $ty {
            #[doc = concat!("Every kind, in the order of [`", stringify!($ty), "::NAMES`].")]
            pub const ALL: [$ty; [$($name),+].len()] = [$(Self::$variant),+];
            #[doc = concat!("The names [`", stringify!($ty), "::from_name`] accepts.")]
            pub const NAMES: &'static [&'static str] = &[$($name),+];

            #[doc = concat!(
                "The kind called `name` (one of [`", stringify!($ty), "::NAMES`]); anything else is ",
                "[`SimError::BadParameter`](crate::SimError::BadParameter) naming `", $param,
                "` and the known names."
            )]
            pub fn from_name(name: &str) -> Result<Self, $crate::SimError> {
                match name {
                    $($name => Ok(Self::$variant),)+
                    _ => Err($crate::SimError::BadParameter {
                        name: $param,
                        reason: format!(
                            concat!("unknown ", $noun, " {:?} (known: {})"),
                            name,
                            Self::NAMES.join(", ")
                        ),
                    }),
                }
            }

            #[doc = concat!("The name [`", stringify!($ty), "::from_name`] takes.")]
            pub fn name(self) -> &'static str {
                match self {
                    $(Self::$variant => $name,)+
                }
            }
        }

        impl core::str::FromStr for $ty {
            type Err = $crate::SimError;
            fn from_str(s: &str) -> Result<Self, $crate::SimError> {
                Self::from_name(s)
            }
        }

        impl core::fmt::Display for $ty {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}
