//! The error type of writing and parsing.

/// Why a modelDescription.xml could not be written or parsed.
///
/// Parse errors carry the byte offset (`position`, 0-based, into the input string) of the
/// element concerned, or of the malformed markup for [`Error::Xml`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The input is not well-formed XML (truncated, mismatched tags, bad attribute syntax,
    /// undefined entity, text outside the root element, ...).
    #[error("malformed XML at byte {position}: {message}")]
    Xml {
        /// Byte offset of the problem.
        position: u64,
        /// What quick-xml (or the tree builder) reported.
        message: String,
    },

    /// The root element is not `<fmiModelDescription>`.
    #[error("root element <{found}> at byte {position} is not <fmiModelDescription>")]
    UnexpectedRoot {
        /// Name of the root element found.
        found: String,
        /// Byte offset of the root element.
        position: u64,
    },

    /// `fmiVersion` is not an FMI 2 version.
    #[error("<fmiModelDescription> at byte {position}: fmiVersion=\"{version}\" is not supported (only FMI 2.0)")]
    UnsupportedVersion {
        /// The `fmiVersion` attribute found.
        version: String,
        /// Byte offset of the root element.
        position: u64,
    },

    /// A required attribute is absent.
    #[error("<{element}> at byte {position}: required attribute `{attribute}` is missing")]
    MissingAttribute {
        /// Element name.
        element: String,
        /// Attribute name.
        attribute: String,
        /// Byte offset of the element.
        position: u64,
    },

    /// An attribute has a value that is not of its type (a bad number, an unknown enumeration
    /// value, lists of different lengths, ...).
    #[error("<{element}> at byte {position}: attribute {attribute}=\"{value}\" is invalid: expected {expected}")]
    InvalidAttribute {
        /// Element name.
        element: String,
        /// Attribute name.
        attribute: String,
        /// The attribute's (unescaped) value.
        value: String,
        /// What would have been accepted.
        expected: String,
        /// Byte offset of the element.
        position: u64,
    },

    /// A required child element is absent.
    #[error("<{parent}> at byte {position}: required element <{element}> is missing")]
    MissingElement {
        /// Name of the element that should contain it.
        parent: String,
        /// Name (or alternatives) of the missing element.
        element: String,
        /// Byte offset of the parent element.
        position: u64,
    },

    /// A construct of FMI 2.0 that this crate does not model and cannot skip without changing
    /// the meaning of the description (an `Enumeration` variable would shift every index).
    #[error("<{element}> at byte {position}: {message}")]
    Unsupported {
        /// Element name.
        element: String,
        /// What is not supported.
        message: String,
        /// Byte offset of the element.
        position: u64,
    },

    /// A NaN or an infinity cannot be written (not allowed by this writer, and rejected by
    /// several importers).
    #[error("cannot write {field}: {value} is not a finite number")]
    NonFiniteNumber {
        /// Which attribute of which element, e.g. `ScalarVariable "phi" / Real@start`.
        field: String,
        /// The offending value.
        value: f64,
    },

    /// A string contains a character that XML 1.0 cannot represent (control characters other
    /// than tab, line feed and carriage return; U+FFFE; U+FFFF).
    #[error("cannot write {field}: character U+{code:04X} is not allowed in XML 1.0")]
    InvalidCharacter {
        /// Which attribute of which element.
        field: String,
        /// The offending code point.
        code: u32,
    },

    /// The FMI 2.0 description has no FMI 3.0 translation with the same variables: two
    /// variables share a value reference (allowed across base types in FMI 2.0, but FMI 3.0
    /// refers to variables by value reference, which must be unique), or an index does not
    /// name a variable.
    #[error("cannot write FMI 3.0: {message}")]
    Fmi3Translation {
        /// What cannot be translated, naming the variables concerned.
        message: String,
    },

    /// The XML writer failed (should not happen when writing to memory).
    #[error("XML writer failed: {0}")]
    Write(String),
}
