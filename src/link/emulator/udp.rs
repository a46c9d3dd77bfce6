//! The emulator's UDP loop: one socket, a cycle clock on absolute deadlines, and the state
//! machine of the parent module doing all the protocol work.

use super::Emulator;
use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// How [`serve`] ends besides the client's stop packet.
pub struct ServeOptions<'a> {
    /// The session ends when the client has sent nothing for this long.
    pub client_timeout: Duration,
    /// Polled between packets: a signal asked the emulator to stop.
    pub stop_requested: &'a dyn Fn() -> bool,
    /// Called once when a client opens the session (e.g. to print its address).
    pub on_client: &'a mut dyn FnMut(SocketAddr),
}

/// Serves one session on `socket`: waits for a start packet, then runs the robot's cycle until
/// the client stops, goes silent, or a stop is requested. The emulator holds the outcome.
///
/// The cycle clock runs on absolute deadlines; when the host runs the loop more than half a cycle
/// late, the clock slips (and the cycle is counted late) instead of sending a burst of statuses,
/// since a real robot's cycles are evenly spaced.
pub fn serve(socket: &UdpSocket, emulator: &mut Emulator, options: ServeOptions) -> io::Result<()> {
    set_timer_slack();
    socket.set_nonblocking(true)?;
    let cycle = emulator.cycle();
    let mut buf = [0u8; 2048];
    let mut out = [0u8; 1024];
    let mut next = Instant::now() + cycle;
    let mut last_from_client = Instant::now();
    let mut announced = false;
    loop {
        if (options.stop_requested)() {
            emulator.end("stopped by a signal");
        }
        if emulator.ended() {
            return Ok(());
        }
        let now = Instant::now();
        if emulator.client().is_some() {
            if !announced {
                announced = true;
                last_from_client = now;
                (options.on_client)(emulator.client().expect("checked"));
            }
            if now.duration_since(last_from_client) > options.client_timeout {
                emulator.end(&format!(
                    "the client sent nothing for {} s",
                    options.client_timeout.as_secs_f64()
                ));
                continue;
            }
        }
        if now >= next {
            if now - next > cycle / 2 {
                emulator.note_late_cycle();
                next = now;
            }
            next += cycle;
            if let Some((to, packet)) = emulator.on_cycle() {
                let n = packet
                    .encode_into(super::PROTOCOL_VERSION, &mut out)
                    .map_err(|e| io::Error::other(e.to_string()))?;
                // A full socket buffer or an unreachable client drops this status, as a lost
                // datagram would; the protocol handles that.
                let _ = socket.send_to(&out[..n], to);
            }
            continue;
        }
        wait_readable(socket, next - now)?;
        loop {
            match socket.recv_from(&mut buf) {
                Ok((n, from)) => {
                    if let Some(reply) = emulator.on_datagram(from, &buf[..n]) {
                        let n = reply
                            .encode_into(super::PROTOCOL_VERSION, &mut out)
                            .map_err(|e| io::Error::other(e.to_string()))?;
                        let _ = socket.send_to(&out[..n], from);
                    }
                    if emulator.client() == Some(from) {
                        last_from_client = Instant::now();
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::Interrupted
                            | io::ErrorKind::ConnectionRefused
                            | io::ErrorKind::ConnectionReset
                    ) => {}
                Err(e) => return Err(e),
            }
        }
    }
}

/// Waits until `socket` is readable or `timeout` passed. `ppoll` takes the timeout in ns on a
/// high-resolution timer; the socket's own receive timeout (SO_RCVTIMEO) is counted in kernel
/// ticks, milliseconds late on a VM, which would make every cycle late.
fn wait_readable(socket: &UdpSocket, timeout: Duration) -> io::Result<()> {
    use std::os::fd::AsRawFd;
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    let mut fd = libc::pollfd {
        fd: socket.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask.
    let r = unsafe { libc::ppoll(&mut fd, 1, &ts, std::ptr::null()) };
    if r < 0 {
        let e = io::Error::last_os_error();
        if e.kind() != io::ErrorKind::Interrupted {
            return Err(e);
        }
    }
    Ok(())
}

/// A timer slack of 1 ns for this thread, so the receive timeouts end on the deadline (Linux's
/// default 50 us slack would make every cycle late by that much).
fn set_timer_slack() {
    // SAFETY: PR_SET_TIMERSLACK takes one integer argument and affects only this thread.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong);
    }
}
