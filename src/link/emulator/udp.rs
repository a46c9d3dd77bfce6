//! The emulator's UDP loop: one socket, a cycle clock on absolute deadlines, and the state
//! machine of the parent module doing all the protocol work.

use super::Emulator;
use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant, SystemTime};

/// How [`serve`] ends besides the client's stop packet.
pub struct ServeOptions<'a> {
    /// The session ends when the client has sent nothing for this long.
    pub client_timeout: Duration,
    /// Polled between packets: a signal asked the emulator to stop.
    pub stop_requested: &'a dyn Fn() -> bool,
    /// Called once when a client opens the session (e.g. to print its address).
    pub on_client: &'a mut dyn FnMut(SocketAddr),
}

/// A datagram read from the socket, with the kernel's receive time.
struct Datagram {
    len: usize,
    from: SocketAddr,
    received: SystemTime,
    bytes: [u8; 2048],
}

/// Serves one session on `socket`: waits for a start packet, then runs the robot's cycle until
/// the client stops, goes silent, or a stop is requested. The emulator holds the outcome.
///
/// The cycle clock runs on absolute deadlines. A datagram counts as arrived when the kernel
/// received it (its SO_TIMESTAMPNS), not when this loop got round to reading it, so a host that
/// runs the loop late does not make the client's answers late: at each cycle, what arrived
/// before its deadline is handled first, what came after waits for the next. When the loop runs
/// more than half a cycle late, the clock slips (and the cycle is counted late) instead of
/// sending a burst of statuses, since a real robot's cycles are evenly spaced.
pub fn serve(socket: &UdpSocket, emulator: &mut Emulator, options: ServeOptions) -> io::Result<()> {
    set_timer_slack();
    socket.set_nonblocking(true)?;
    enable_receive_timestamps(socket)?;
    let cycle = emulator.cycle();
    let mut out = [0u8; 1024];
    let mut next = Instant::now() + cycle;
    let mut last_from_client = Instant::now();
    let mut announced = false;
    let empty = || {
        Box::new(Datagram {
            len: 0,
            from: SocketAddr::from(([0, 0, 0, 0], 0)),
            received: SystemTime::UNIX_EPOCH,
            bytes: [0; 2048],
        })
    };
    let mut scratch = empty();
    // A datagram read early that arrived after the cycle's deadline: handled after the cycle.
    let mut held = empty();
    let mut holding = false;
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
            // Everything that arrived before this cycle's deadline is the robot's to use now.
            let deadline = SystemTime::now() - (now - next);
            if holding && held.received <= deadline {
                holding = false;
                handle(socket, emulator, &held, &mut out, &mut last_from_client)?;
            }
            while !holding && recv_stamped(socket, &mut scratch)? {
                if scratch.received <= deadline {
                    handle(socket, emulator, &scratch, &mut out, &mut last_from_client)?;
                } else {
                    std::mem::swap(&mut held, &mut scratch);
                    holding = true;
                }
            }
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
            if holding {
                holding = false;
                handle(socket, emulator, &held, &mut out, &mut last_from_client)?;
            }
            continue;
        }
        wait_readable(socket, next - now)?;
        while recv_stamped(socket, &mut scratch)? {
            handle(socket, emulator, &scratch, &mut out, &mut last_from_client)?;
            if Instant::now() >= next {
                break;
            }
        }
    }
}

/// Hands one datagram to the emulator and sends its reply.
fn handle(
    socket: &UdpSocket,
    emulator: &mut Emulator,
    d: &Datagram,
    out: &mut [u8],
    last_from_client: &mut Instant,
) -> io::Result<()> {
    if let Some(reply) = emulator.on_datagram(d.from, &d.bytes[..d.len]) {
        let n = reply
            .encode_into(super::PROTOCOL_VERSION, out)
            .map_err(|e| io::Error::other(e.to_string()))?;
        let _ = socket.send_to(&out[..n], d.from);
    }
    if emulator.client() == Some(d.from) {
        *last_from_client = Instant::now();
    }
    Ok(())
}

/// Asks the kernel to stamp each datagram with its receive time (SO_TIMESTAMPNS).
fn enable_receive_timestamps(socket: &UdpSocket) -> io::Result<()> {
    use std::os::fd::AsRawFd;
    let on: libc::c_int = 1;
    // SAFETY: a valid socket, an int option of the right size.
    let r = unsafe {
        libc::setsockopt(
            socket.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_TIMESTAMPNS,
            &on as *const libc::c_int as *const libc::c_void,
            std::mem::size_of::<libc::c_int>() as libc::socklen_t,
        )
    };
    if r < 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// Reads one datagram with its kernel receive time into `d`; false when none is waiting.
fn recv_stamped(socket: &UdpSocket, d: &mut Datagram) -> io::Result<bool> {
    use std::os::fd::AsRawFd;
    loop {
        // SAFETY: zeroed plain-old-data structures, filled by recvmsg below.
        let mut addr: libc::sockaddr_storage = unsafe { std::mem::zeroed() };
        let mut control = [0u64; 8];
        let mut iov = libc::iovec {
            iov_base: d.bytes.as_mut_ptr() as *mut libc::c_void,
            iov_len: d.bytes.len(),
        };
        // SAFETY: zeroed msghdr, then every pointer set to a live buffer of the given size.
        let mut msg: libc::msghdr = unsafe { std::mem::zeroed() };
        msg.msg_name = &mut addr as *mut libc::sockaddr_storage as *mut libc::c_void;
        msg.msg_namelen = std::mem::size_of::<libc::sockaddr_storage>() as libc::socklen_t;
        msg.msg_iov = &mut iov;
        msg.msg_iovlen = 1;
        msg.msg_control = control.as_mut_ptr() as *mut libc::c_void;
        msg.msg_controllen = std::mem::size_of_val(&control) as _;
        // SAFETY: msg points at live buffers for the duration of the call.
        let n = unsafe { libc::recvmsg(socket.as_raw_fd(), &mut msg, libc::MSG_DONTWAIT) };
        if n < 0 {
            let e = io::Error::last_os_error();
            match e.kind() {
                io::ErrorKind::WouldBlock => return Ok(false),
                io::ErrorKind::Interrupted
                | io::ErrorKind::ConnectionRefused
                | io::ErrorKind::ConnectionReset => continue,
                _ => return Err(e),
            }
        }
        d.len = n as usize;
        d.received = SystemTime::now();
        // SAFETY: the control buffer was filled by recvmsg; CMSG_* walk it within its length.
        unsafe {
            let mut c = libc::CMSG_FIRSTHDR(&msg);
            while !c.is_null() {
                if (*c).cmsg_level == libc::SOL_SOCKET && (*c).cmsg_type == libc::SCM_TIMESTAMPNS {
                    let ts = std::ptr::read_unaligned(libc::CMSG_DATA(c) as *const libc::timespec);
                    d.received =
                        SystemTime::UNIX_EPOCH + Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32);
                }
                c = libc::CMSG_NXTHDR(&msg, c);
            }
        }
        d.from = match addr.ss_family as libc::c_int {
            libc::AF_INET => {
                // SAFETY: the family says this storage holds a sockaddr_in.
                let a = unsafe { *(&addr as *const _ as *const libc::sockaddr_in) };
                SocketAddr::from((
                    std::net::Ipv4Addr::from(u32::from_be(a.sin_addr.s_addr)),
                    u16::from_be(a.sin_port),
                ))
            }
            libc::AF_INET6 => {
                // SAFETY: the family says this storage holds a sockaddr_in6.
                let a = unsafe { *(&addr as *const _ as *const libc::sockaddr_in6) };
                SocketAddr::from((
                    std::net::Ipv6Addr::from(a.sin6_addr.s6_addr),
                    u16::from_be(a.sin6_port),
                ))
            }
            _ => continue,
        };
        return Ok(true);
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
