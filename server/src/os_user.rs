//! The operating system's user and group database, for callers on the Unix
//! socket: the kernel tells the server a peer's uid, and these lookups turn
//! it into the name a study is owned by and decide group membership.
//!
//! Names come from `getpwuid_r`/`getgrnam_r`/`getgrouplist` (so NSS sources
//! such as LDAP work as they do for `ls -l`), through fixed-size buffers
//! that grow on `ERANGE`.

use std::ffi::{CStr, CString};

/// The login name of `uid`, or `uid:N` when the database has none (a
/// container without the user, for instance): still unique, never spoofable.
pub fn name_of(uid: u32) -> String {
    lookup_name(uid).unwrap_or_else(|| format!("uid:{uid}"))
}

fn lookup_name(uid: u32) -> Option<String> {
    let mut buf = vec![0u8; 1024];
    loop {
        // SAFETY: `passwd` and `buf` outlive the call; the result points into them.
        let mut passwd: libc::passwd = unsafe { std::mem::zeroed() };
        let mut found: *mut libc::passwd = std::ptr::null_mut();
        let rc = unsafe { libc::getpwuid_r(uid, &mut passwd, buf.as_mut_ptr().cast(), buf.len(), &mut found) };
        if rc == libc::ERANGE && buf.len() < 1 << 20 {
            buf.resize(buf.len() * 2, 0);
            continue;
        }
        if rc != 0 || found.is_null() {
            return None;
        }
        // SAFETY: on success `pw_name` is a NUL-terminated string inside `buf`.
        let name = unsafe { CStr::from_ptr(passwd.pw_name) };
        return name.to_str().ok().map(str::to_owned);
    }
}

/// The uid of the login `name`, if there is one.
pub fn uid_of(name: &str) -> Option<u32> {
    let name = CString::new(name).ok()?;
    let mut buf = vec![0u8; 1024];
    loop {
        // SAFETY: as in `lookup_name`.
        let mut passwd: libc::passwd = unsafe { std::mem::zeroed() };
        let mut found: *mut libc::passwd = std::ptr::null_mut();
        let rc =
            unsafe { libc::getpwnam_r(name.as_ptr(), &mut passwd, buf.as_mut_ptr().cast(), buf.len(), &mut found) };
        if rc == libc::ERANGE && buf.len() < 1 << 20 {
            buf.resize(buf.len() * 2, 0);
            continue;
        }
        return (rc == 0 && !found.is_null()).then_some(passwd.pw_uid);
    }
}

/// The gid of the group `name`, if there is one.
pub fn gid_of(group: &str) -> Option<u32> {
    let group = CString::new(group).ok()?;
    let mut buf = vec![0u8; 4096];
    loop {
        // SAFETY: `grp` and `buf` outlive the call.
        let mut grp: libc::group = unsafe { std::mem::zeroed() };
        let mut found: *mut libc::group = std::ptr::null_mut();
        let rc = unsafe { libc::getgrnam_r(group.as_ptr(), &mut grp, buf.as_mut_ptr().cast(), buf.len(), &mut found) };
        if rc == libc::ERANGE && buf.len() < 1 << 22 {
            buf.resize(buf.len() * 2, 0);
            continue;
        }
        return (rc == 0 && !found.is_null()).then_some(grp.gr_gid);
    }
}

/// Whether the user `name` (primary group `primary_gid`) is in group `gid`,
/// as primary or supplementary group.
pub fn in_group(name: &str, primary_gid: u32, gid: u32) -> bool {
    if primary_gid == gid {
        return true;
    }
    let Ok(user) = CString::new(name) else { return false };
    let mut groups = vec![0 as libc::gid_t; 64];
    loop {
        let mut count = groups.len() as libc::c_int;
        // SAFETY: `groups` holds `count` entries; the call writes at most that many.
        let rc = unsafe { libc::getgrouplist(user.as_ptr(), primary_gid, groups.as_mut_ptr(), &mut count) };
        if rc >= 0 {
            return groups[..count as usize].contains(&gid);
        }
        if groups.len() >= 1 << 16 {
            return false;
        }
        // On -1, `count` holds the number needed.
        let needed = (count as usize).max(groups.len() * 2);
        groups.resize(needed, 0);
    }
}

/// The server process's own uid: its user is an admin on its own socket.
pub fn current_uid() -> u32 {
    // SAFETY: geteuid cannot fail.
    unsafe { libc::geteuid() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn root_and_unknown_uids_have_names() {
        assert_eq!(name_of(0), "root");
        assert_eq!(uid_of("root"), Some(0));
        // A uid no system assigns still gets a distinct name.
        assert_eq!(name_of(u32::MAX - 7), format!("uid:{}", u32::MAX - 7));
        assert_eq!(uid_of("no-such-user-rmuq"), None);
        assert_eq!(gid_of("no-such-group-rmuq"), None);
    }

    #[test]
    fn the_primary_group_counts_as_membership() {
        let root_gid = gid_of("root").expect("a root group");
        assert!(in_group("root", root_gid, root_gid));
        assert!(!in_group("root", root_gid, u32::MAX - 1));
    }
}
