//! Sets of named bit flags: one pattern for the controller's [`crate::control::Faults`] and
//! any other flag set of the system (e.g. the ROS 2 node's faults), without a dependency.

/// Defines a flag-set newtype `struct Name(pub u32)` with one constant per flag, the empty
/// set `NONE`, the flags' printed names (`NAMES`), `contains`, `intersects`, `insert`,
/// `remove`, `without`, `is_empty`, `names`, the bit operators `|`, `&`, `|=`, and a
/// `Display` that joins the set flags' names with `|` (`none` when empty).
///
/// ```
/// gazestab_core::flag_set! {
///     /// What a lamp reports.
///     pub struct Lamp {
///         /// The bulb is out.
///         const BULB_OUT = 1 << 0, "bulb_out";
///         /// Running on the battery.
///         const ON_BATTERY = 1 << 1, "on_battery";
///     }
/// }
/// let mut f = Lamp::NONE;
/// assert!(f.is_empty() && f.to_string() == "none");
/// f.insert(Lamp::ON_BATTERY);
/// assert!(f.contains(Lamp::ON_BATTERY) && !f.contains(Lamp::BULB_OUT));
/// assert_eq!((f | Lamp::BULB_OUT).to_string(), "bulb_out|on_battery");
/// assert_eq!((f | Lamp::BULB_OUT).without(Lamp::ON_BATTERY), Lamp::BULB_OUT);
/// ```
#[macro_export]
macro_rules! flag_set {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[$flag_meta:meta])*
                const $flag:ident = $bits:expr, $text:literal;
            )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
        $vis struct $name(pub u32);

        impl $name {
            $(
                $(#[$flag_meta])*
                pub const $flag: $name = $name($bits);
            )*

            /// The empty set.
            pub const NONE: $name = $name(0);

            /// Every flag with its printed name, in declaration order.
            pub const NAMES: &'static [($name, &'static str)] = &[$(($name::$flag, $text)),*];

            /// True if every flag of `other` is set.
            pub fn contains(self, other: $name) -> bool {
                self.0 & other.0 == other.0
            }

            /// True if any flag of `other` is set.
            pub fn intersects(self, other: $name) -> bool {
                self.0 & other.0 != 0
            }

            /// Sets the flags of `other`.
            pub fn insert(&mut self, other: $name) {
                self.0 |= other.0;
            }

            /// Clears the flags of `other`.
            pub fn remove(&mut self, other: $name) {
                self.0 &= !other.0;
            }

            /// The flags of `self` that are not in `other`.
            pub fn without(self, other: $name) -> $name {
                $name(self.0 & !other.0)
            }

            /// True when no flag is set.
            pub fn is_empty(self) -> bool {
                self.0 == 0
            }

            /// The names of the set flags, in declaration order.
            pub fn names(self) -> impl Iterator<Item = &'static str> {
                $name::NAMES
                    .iter()
                    .filter(move |(f, _)| self.contains(*f))
                    .map(|(_, n)| *n)
            }
        }

        impl ::std::ops::BitOr for $name {
            type Output = $name;
            fn bitor(self, other: $name) -> $name {
                $name(self.0 | other.0)
            }
        }

        impl ::std::ops::BitOrAssign for $name {
            fn bitor_assign(&mut self, other: $name) {
                self.0 |= other.0;
            }
        }

        impl ::std::ops::BitAnd for $name {
            type Output = $name;
            fn bitand(self, other: $name) -> $name {
                $name(self.0 & other.0)
            }
        }

        impl ::std::fmt::Display for $name {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                let mut first = true;
                for n in self.names() {
                    if !first {
                        f.write_str("|")?;
                    }
                    f.write_str(n)?;
                    first = false;
                }
                if first {
                    f.write_str("none")?;
                }
                Ok(())
            }
        }
    };
}
