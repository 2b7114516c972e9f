//! The runtime's own nodes (wait, set a value, compare, log, and the test leaves `Script` and `Check`),
//! registered as the built-in plugin "tuck-runtime core". The product's plugins are linked by the application, not here.

mod compare;
mod log_message;
mod script;
mod set_value;
mod wait;

use tuck_api::{RegisterError, Registrar};

/// The runtime's own general-purpose nodes.
pub fn register_core(r: &mut Registrar) -> Result<(), RegisterError> {
    r.node::<wait::Wait>()?;
    r.node::<set_value::SetValue>()?;
    r.node::<compare::Compare>()?;
    r.node::<log_message::LogMessage>()?;
    r.node::<script::Script>()?;
    r.node::<script::Check>()?;
    Ok(())
}
