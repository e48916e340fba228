//! Named choices: views, quantities, specular antialiasing and glint methods, SIMD
//! levels. Each is parsed in one place, its [`std::str::FromStr`], from the one list
//! of its names ([`Named::NAMES`]), and a name that is not on the list gets one error,
//! [`UnknownName`], that lists them all. The CLI, the browser inspector and the
//! environment variables all parse through it, so a name means the same everywhere and
//! every refusal reads the same.

/// A choice that goes by name.
pub trait Named: Sized + Copy + 'static {
    /// What the choice is, for errors: `"view"`, `"glint method"`.
    const WHAT: &'static str;
    /// Every value by its name, in the order an error lists them.
    const NAMES: &'static [(&'static str, Self)];

    /// The value's name (the first one listed for it).
    fn name_of(self) -> &'static str
    where
        Self: PartialEq,
    {
        Self::NAMES
            .iter()
            .find(|(_, v)| *v == self)
            .map_or("?", |(n, _)| n)
    }
}

/// The value of `T` named `name` (surrounding white space ignored).
pub fn parse<T: Named>(name: &str) -> Result<T, UnknownName> {
    let trimmed = name.trim();
    T::NAMES
        .iter()
        .find(|(n, _)| *n == trimmed)
        .map(|(_, v)| *v)
        .ok_or_else(|| UnknownName::new(T::WHAT, name, T::NAMES.iter().map(|(n, _)| *n)))
}

/// A name that is not one of a choice's names: `unknown view "x" (one of: color, ...)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownName {
    /// What was being named (`"view"`).
    pub what: &'static str,
    /// The name given.
    pub given: String,
    /// Every name that would have been accepted.
    pub names: Vec<&'static str>,
}

impl UnknownName {
    /// The error for `given`, a name of `what` that is none of `names`.
    pub fn new(
        what: &'static str,
        given: &str,
        names: impl IntoIterator<Item = &'static str>,
    ) -> UnknownName {
        UnknownName {
            what,
            given: given.to_string(),
            names: names.into_iter().collect(),
        }
    }
}

impl std::fmt::Display for UnknownName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "unknown {} {:?} (one of: {})",
            self.what,
            self.given,
            self.names.join(", ")
        )
    }
}

impl std::error::Error for UnknownName {}

/// `FromStr` through [`parse`] for a [`Named`] type.
macro_rules! from_str_by_name {
    ($t:ty) => {
        impl std::str::FromStr for $t {
            type Err = $crate::name::UnknownName;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                $crate::name::parse(s)
            }
        }
    };
}
pub(crate) use from_str_by_name;

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Fruit {
        Apple,
        Pear,
    }
    impl Named for Fruit {
        const WHAT: &'static str = "fruit";
        const NAMES: &'static [(&'static str, Fruit)] =
            &[("apple", Fruit::Apple), ("pear", Fruit::Pear)];
    }
    from_str_by_name!(Fruit);

    #[test]
    fn names_parse_and_unknown_ones_list_every_name() {
        assert_eq!(" pear ".parse::<Fruit>(), Ok(Fruit::Pear));
        assert_eq!(Fruit::Apple.name_of(), "apple");
        let e = "plum".parse::<Fruit>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown fruit \"plum\" (one of: apple, pear)"
        );
    }
}
