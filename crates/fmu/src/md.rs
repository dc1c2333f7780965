//! What capsimo reads of an FMI 2.0 `modelDescription.xml`.

use std::path::Path;

use crate::error::FmuError;

/// Base type of a scalar variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    /// `fmi2Real`.
    Real,
    /// `fmi2Integer` (also `Enumeration`).
    Integer,
    /// `fmi2Boolean`.
    Boolean,
    /// `fmi2String` (never mapped).
    String,
}

/// One `<ScalarVariable>`.
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarVariable {
    /// Variable name.
    pub name: String,
    /// Value reference.
    pub vr: u32,
    /// Base type.
    pub ty: VarType,
    /// `causality` attribute (`"local"` when absent).
    pub causality: String,
    /// `unit` attribute of a Real, if any.
    pub unit: Option<String>,
}

/// The parts of a model description capsimo uses.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelDescription {
    /// `fmiVersion`.
    pub fmi_version: String,
    /// `modelName`.
    pub model_name: String,
    /// `guid`.
    pub guid: String,
    /// `generationTool`, if given (capsimo's own FMUs say `capsimo <version>`).
    pub generation_tool: Option<String>,
    /// `modelIdentifier` of `<CoSimulation>` (the binary's file stem).
    pub model_identifier: String,
    /// `canBeInstantiatedOnlyOncePerProcess`.
    pub only_once_per_process: bool,
    /// `canHandleVariableCommunicationStepSize`.
    pub variable_step: bool,
    /// All scalar variables.
    pub variables: Vec<ScalarVariable>,
}

/// Most `<ScalarVariable>`s a model description may declare (counted before
/// the XML is parsed).
pub const MAX_VARIABLES: usize = 100_000;
/// Most XML nodes (elements, attributes' parents, text) of a model description;
/// bounds the parsed document's memory (about 100 bytes a node).
pub const MAX_XML_NODES: u32 = 1_000_000;

/// Most bytes `modelDescription.xml` may have (16 MiB).
pub const MAX_MODEL_DESCRIPTION_BYTES: u64 = 16 << 20;

/// The XML document of the model description of the FMU at `path` (for
/// messages), refused over [`MAX_MODEL_DESCRIPTION_BYTES`], over
/// [`MAX_VARIABLES`] variables or over [`MAX_XML_NODES`] nodes.
fn bounded_document<'x>(xml: &'x str, path: &Path) -> Result<roxmltree::Document<'x>, FmuError> {
    let over = |limit: &'static str, value: u64| FmuError::ArchiveLimit {
        path: path.to_path_buf(),
        limit,
        value,
        entry: "modelDescription.xml".to_string(),
    };
    let max_bytes = MAX_MODEL_DESCRIPTION_BYTES;
    if xml.len() as u64 > max_bytes {
        return Err(over("bytes of modelDescription.xml", max_bytes));
    }
    if xml.matches("<ScalarVariable").count() > MAX_VARIABLES {
        return Err(over("variables", MAX_VARIABLES as u64));
    }
    let options = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: MAX_XML_NODES,
    };
    roxmltree::Document::parse_with_options(xml, options).map_err(|e| match e {
        roxmltree::Error::NodesLimitReached => over("XML nodes", u64::from(MAX_XML_NODES)),
        e => FmuError::ModelDescription {
            path: path.to_path_buf(),
            message: format!("not valid XML: {e}"),
        },
    })
}

/// One `<ScalarVariable>` element; `bad` makes the error of a malformed one.
fn scalar_variable(
    sv: roxmltree::Node<'_, '_>,
    bad: impl Fn(String) -> FmuError,
) -> Result<ScalarVariable, FmuError> {
    let name = sv
        .attribute("name")
        .ok_or_else(|| bad("a <ScalarVariable> has no `name`".into()))?
        .to_string();
    let vr = sv
        .attribute("valueReference")
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| bad(format!("variable \"{name}\" has no valid `valueReference`")))?;
    let typed = sv.children().find(|n| n.is_element());
    let ty = match typed.map(|n| n.tag_name().name()) {
        Some("Real") => VarType::Real,
        Some("Integer" | "Enumeration") => VarType::Integer,
        Some("Boolean") => VarType::Boolean,
        Some("String") => VarType::String,
        other => {
            return Err(bad(format!(
                "variable \"{name}\" has no type element (found {other:?})"
            )));
        }
    };
    Ok(ScalarVariable {
        name,
        vr,
        ty,
        causality: sv.attribute("causality").unwrap_or("local").to_string(),
        unit: typed.and_then(|n| n.attribute("unit")).map(str::to_string),
    })
}

impl ModelDescription {
    /// Parses the XML text of the FMU at `path` (for messages). Text over
    /// [`MAX_MODEL_DESCRIPTION_BYTES`], over [`MAX_VARIABLES`] variables or
    /// over [`MAX_XML_NODES`] nodes is refused.
    pub fn parse(xml: &str, path: &Path) -> Result<ModelDescription, FmuError> {
        let bad = |message: String| FmuError::ModelDescription {
            path: path.to_path_buf(),
            message,
        };
        let doc = bounded_document(xml, path)?;
        let root = doc.root_element();
        if root.tag_name().name() != "fmiModelDescription" {
            return Err(bad(format!(
                "root element <{}>, expected <fmiModelDescription>",
                root.tag_name().name()
            )));
        }
        let fmi_version = root.attribute("fmiVersion").unwrap_or("").to_string();
        if fmi_version != "2.0" {
            return Err(FmuError::Version {
                path: path.to_path_buf(),
                version: fmi_version,
            });
        }
        let required = |attr: &str| {
            root.attribute(attr)
                .map(str::to_string)
                .ok_or_else(|| bad(format!("<fmiModelDescription> has no `{attr}`")))
        };
        let model_name = required("modelName")?;
        let guid = required("guid")?;
        let cs = root
            .children()
            .find(|n| n.has_tag_name("CoSimulation"))
            .ok_or_else(|| FmuError::NoCoSimulation {
                path: path.to_path_buf(),
            })?;
        let flag = |attr: &str| cs.attribute(attr) == Some("true");
        let model_identifier = cs
            .attribute("modelIdentifier")
            .ok_or_else(|| bad("<CoSimulation> has no `modelIdentifier`".into()))?
            .to_string();
        let list = root.children().find(|n| n.has_tag_name("ModelVariables"));
        let variables = list
            .iter()
            .flat_map(|l| l.children())
            .filter(|n| n.has_tag_name("ScalarVariable"))
            .map(|sv| scalar_variable(sv, bad))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(ModelDescription {
            fmi_version,
            model_name,
            guid,
            generation_tool: root.attribute("generationTool").map(str::to_string),
            model_identifier,
            only_once_per_process: flag("canBeInstantiatedOnlyOncePerProcess"),
            variable_step: flag("canHandleVariableCommunicationStepSize"),
            variables,
        })
    }

    /// Whether capsimo exported this FMU (`generationTool="capsimo …"`).
    pub fn is_capsimo_export(&self) -> bool {
        self.generation_tool
            .as_deref()
            .is_some_and(|t| t == "capsimo" || t.starts_with("capsimo "))
    }

    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.variables.iter().find(|v| v.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const XML: &str = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{1}">
  <CoSimulation modelIdentifier="m_id" canBeInstantiatedOnlyOncePerProcess="true" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="3" causality="output"><Real unit="m"/></ScalarVariable>
    <ScalarVariable name="on" valueReference="0" causality="input"><Boolean start="true"/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;

    #[test]
    fn reads_what_the_host_needs() {
        let md = ModelDescription::parse(XML, Path::new("m.fmu")).unwrap();
        assert_eq!(
            (md.model_identifier.as_str(), md.guid.as_str()),
            ("m_id", "{1}")
        );
        assert!(md.only_once_per_process && md.variable_step);
        let x = md.variable("x").unwrap();
        assert_eq!(
            (x.vr, x.ty, x.causality.as_str(), x.unit.as_deref()),
            (3, VarType::Real, "output", Some("m"))
        );
        assert_eq!(md.variable("on").unwrap().ty, VarType::Boolean);
    }

    #[test]
    fn other_versions_and_model_exchange_only_are_named() {
        let v3 = XML.replace("fmiVersion=\"2.0\"", "fmiVersion=\"3.0\"");
        assert!(
            matches!(ModelDescription::parse(&v3, Path::new("m.fmu")), Err(FmuError::Version { version, .. }) if version == "3.0")
        );
        let me = XML.replace("CoSimulation", "ModelExchange");
        assert!(matches!(
            ModelDescription::parse(&me, Path::new("m.fmu")),
            Err(FmuError::NoCoSimulation { .. })
        ));
        let err = ModelDescription::parse("<a", Path::new("m.fmu")).unwrap_err();
        assert!(
            err.to_string()
                .contains("m.fmu: modelDescription.xml: not valid XML"),
            "{err}"
        );
    }
}
