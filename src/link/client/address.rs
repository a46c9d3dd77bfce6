//! The robot's Stream Motion address, `stmo://ADDR`, as the link accepts it.

use std::net::IpAddr;

/// The only port `fanuc_ucl`'s client sends to: the robot's Stream Motion port.
pub const STMO_PORT: u16 = 60015;

/// Parses `stmo://ADDR` or `stmo://ADDR:60015` (ADDR an IP address) into the robot's address;
/// Err says what is accepted.
pub fn parse_robot_link(text: &str) -> Result<IpAddr, String> {
    let accepted = "accepted: stmo://ADDR or stmo://ADDR:60015 with ADDR an IP address, e.g. stmo://192.168.0.10";
    let rest = text
        .strip_prefix("stmo://")
        .ok_or_else(|| format!("`{text}` is not a robot link; {accepted}"))?;
    if let Ok(ip) = rest.parse::<IpAddr>() {
        return Ok(ip);
    }
    let addr = rest
        .parse::<std::net::SocketAddr>()
        .map_err(|_| format!("`{text}`: `{rest}` is not an IP address; {accepted}"))?;
    if addr.port() != STMO_PORT {
        return Err(format!(
            "`{text}`: port {} is not the Stream Motion port {STMO_PORT}, the only one fanuc_ucl's client sends to; {accepted}",
            addr.port()
        ));
    }
    Ok(addr.ip())
}
