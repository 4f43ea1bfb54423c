//! The lab's certificates (`aibmi lab certs`): a lab CA, and one certificate per host whose common name
//! is the host's name and whose alternative names are its addresses (from its listening endpoints) and
//! its name. Every link of a secured lab is mutual TLS on them: a peer proves which host it is, and access
//! control is by that name. Keys are written readable by their owner only (mode 0600).

use std::path::{Path, PathBuf};

use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};

use crate::error::{Result, StudyError};
use crate::lab::LabFile;

/// The CA's certificate, in a certificate folder.
pub const CA_CERT: &str = "ca.pem";
/// The CA's key, in a certificate folder (it stays on the operator's PC).
pub const CA_KEY: &str = "ca.key";
/// Days a lab CA is valid.
pub const CA_DAYS: i64 = 3650;
/// Days a host certificate is valid.
pub const HOST_DAYS: i64 = 730;

/// A host's certificate in `dir`.
pub fn host_cert(dir: &Path, host: &str) -> PathBuf {
    dir.join(format!("{host}.pem"))
}

/// A host's key in `dir`.
pub fn host_key(dir: &Path, host: &str) -> PathBuf {
    dir.join(format!("{host}.key"))
}

fn certs_error(what: impl std::fmt::Display) -> StudyError {
    StudyError::Options(format!("certificates: {what}"))
}

/// The names a host's certificate is valid for: its name, and the address of each of its listening
/// endpoints (`tls/10.0.0.2:7447` -> 10.0.0.2; a host name stays a name).
pub fn alt_names(lab: &LabFile, host: &str) -> Vec<String> {
    let mut names = vec![host.to_owned()];
    for endpoint in lab.hosts.get(host).map_or(&[][..], |h| &h.zenoh.listen) {
        let address = endpoint
            .split_once('/')
            .map_or(endpoint.as_str(), |(_, a)| a);
        let address = address.split('#').next().unwrap_or(address);
        let name = match address.rsplit_once(':') {
            Some((name, port)) if port.parse::<u16>().is_ok() => name,
            _ => address,
        };
        let name = name.trim_start_matches('[').trim_end_matches(']');
        if !name.is_empty() && !names.iter().any(|n| n == name) {
            names.push(name.to_owned());
        }
    }
    names
}

/// What [`issue`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Issued {
    /// The CA's certificate, when it was made now.
    pub ca: Option<PathBuf>,
    /// Each host's certificate and key, and the names the certificate is valid for.
    pub hosts: Vec<(String, PathBuf, PathBuf, Vec<String>)>,
}

/// Makes a lab CA in `dir` and a certificate for every host of `lab`; with `renew`, replaces that host's
/// certificate only, signed by the CA already in `dir`. A folder that holds a CA is never overwritten
/// without `renew` (its hosts' certificates would all stop working).
pub fn issue(lab: &LabFile, dir: &Path, renew: Option<&str>) -> Result<Issued> {
    std::fs::create_dir_all(dir).map_err(|e| aibmi_proto::FileError::new(dir, &e))?;
    let (ca_cert, ca_key) = (dir.join(CA_CERT), dir.join(CA_KEY));
    let (issuer, made, hosts) = match renew {
        Some(host) => {
            lab.check_host(host)?;
            let key = KeyPair::from_pem(&aibmi_proto::files::read_text(&ca_key)?)
                .map_err(|e| certs_error(format!("{}: not a key: {e}", ca_key.display())))?;
            let issuer = Issuer::from_ca_cert_pem(&aibmi_proto::files::read_text(&ca_cert)?, key)
                .map_err(|e| {
                certs_error(format!("{}: not a CA certificate: {e}", ca_cert.display()))
            })?;
            (issuer, None, vec![host.to_owned()])
        }
        None => {
            if ca_cert.exists() {
                return Err(certs_error(format!(
                    "{} already holds a lab CA: its hosts' certificates would all stop working. \
                     Use --renew HOST to replace one host's certificate, or another folder",
                    dir.display()
                )));
            }
            let key = KeyPair::generate().map_err(certs_error)?;
            let mut params = CertificateParams::new(Vec::<String>::new()).map_err(certs_error)?;
            params
                .distinguished_name
                .push(DnType::CommonName, format!("{} lab CA", lab.lab));
            params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
            params.key_usages = vec![
                KeyUsagePurpose::KeyCertSign,
                KeyUsagePurpose::CrlSign,
                KeyUsagePurpose::DigitalSignature,
            ];
            valid_for(&mut params, CA_DAYS);
            let cert = params.self_signed(&key).map_err(certs_error)?;
            write_key(&ca_key, &key.serialize_pem())?;
            aibmi_proto::files::write(&ca_cert, cert.pem())?;
            (
                Issuer::new(params, key),
                Some(ca_cert),
                lab.hosts.keys().cloned().collect(),
            )
        }
    };
    let mut issued = Issued {
        ca: made,
        hosts: Vec::new(),
    };
    for host in hosts {
        let names = alt_names(lab, &host);
        let key = KeyPair::generate().map_err(certs_error)?;
        let mut params = CertificateParams::new(names.clone()).map_err(certs_error)?;
        params.distinguished_name.push(DnType::CommonName, &host);
        params.extended_key_usages = vec![
            ExtendedKeyUsagePurpose::ServerAuth,
            ExtendedKeyUsagePurpose::ClientAuth,
        ];
        params.key_usages = vec![
            KeyUsagePurpose::DigitalSignature,
            KeyUsagePurpose::KeyEncipherment,
        ];
        valid_for(&mut params, HOST_DAYS);
        let cert = params.signed_by(&key, &issuer).map_err(certs_error)?;
        let (cert_path, key_path) = (host_cert(dir, &host), host_key(dir, &host));
        write_key(&key_path, &key.serialize_pem())?;
        aibmi_proto::files::write(&cert_path, cert.pem())?;
        issued.hosts.push((host, cert_path, key_path, names));
    }
    Ok(issued)
}

/// From a day ago (clocks that are a little behind) for `days`.
fn valid_for(params: &mut CertificateParams, days: i64) {
    let now = time::OffsetDateTime::now_utc();
    params.not_before = now - time::Duration::days(1);
    params.not_after = now + time::Duration::days(days);
}

/// Writes a private key readable by its owner only.
fn write_key(path: &Path, pem: &str) -> Result<()> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let _ = std::fs::remove_file(path);
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(path)
        .map_err(|e| aibmi_proto::FileError::new(path, &e))?;
    file.write_all(pem.as_bytes())
        .map_err(|e| aibmi_proto::FileError::new(path, &e))?;
    Ok(())
}

/// Checks `host`'s TLS files before it joins the lab: each readable, the certificate valid now, signed
/// by the lab's CA and made for `host` (its common name), and the key the certificate's own. Fails
/// naming the file and the reason (a TLS handshake that fails later says neither).
pub fn check_host_files(tls: &aibmi_runtime::TlsFiles, host: &str) -> Result<()> {
    let bad = |p: &Path, why: String| certs_error(format!("{}: {why}", p.display()));
    let ca_pem = std::fs::read(&tls.ca).map_err(|e| aibmi_proto::FileError::new(&tls.ca, &e))?;
    let cert_pem = std::fs::read(&tls.certificate)
        .map_err(|e| aibmi_proto::FileError::new(&tls.certificate, &e))?;
    let key_pem = aibmi_proto::files::read_text(&tls.key)?;
    let pem = |p: &Path, bytes: &[u8]| {
        x509_parser::pem::parse_x509_pem(bytes)
            .map(|(_, pem)| pem)
            .map_err(|e| bad(p, format!("not a PEM certificate: {e}")))
    };
    let (ca_pem, cert_pem) = (pem(&tls.ca, &ca_pem)?, pem(&tls.certificate, &cert_pem)?);
    let ca = ca_pem
        .parse_x509()
        .map_err(|e| bad(&tls.ca, format!("not a certificate: {e}")))?;
    let cert = cert_pem
        .parse_x509()
        .map_err(|e| bad(&tls.certificate, format!("not a certificate: {e}")))?;
    let now = x509_parser::time::ASN1Time::now();
    for (path, c) in [(&tls.ca, &ca), (&tls.certificate, &cert)] {
        let v = c.validity();
        if now > v.not_after {
            return Err(bad(path, format!("expired on {}", v.not_after)));
        }
        if now < v.not_before {
            return Err(bad(path, format!("not valid before {}", v.not_before)));
        }
    }
    cert.verify_signature(Some(ca.public_key())).map_err(|_| {
        bad(
            &tls.certificate,
            format!("not signed by the lab's CA ({})", tls.ca.display()),
        )
    })?;
    let cn = cert
        .subject()
        .iter_common_name()
        .next()
        .and_then(|c| c.as_str().ok())
        .unwrap_or("");
    if cn != host {
        return Err(bad(
            &tls.certificate,
            format!("made for host {cn:?}, not {host}"),
        ));
    }
    let key = KeyPair::from_pem(&key_pem)
        .map_err(|e| bad(&tls.key, format!("not a private key: {e}")))?;
    if key.public_key_raw() != &cert.public_key().subject_public_key.data[..] {
        return Err(bad(
            &tls.key,
            format!("not the key of {}", tls.certificate.display()),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn lab() -> LabFile {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/lab/four-hosts.toml"),
        )
        .unwrap();
        LabFile::parse(&text).unwrap()
    }

    /// The common name and alternative names of the certificate at `path`.
    fn names_in(path: &Path) -> (String, Vec<String>) {
        let pem = std::fs::read_to_string(path).unwrap();
        let (_, pem) = x509_parser::pem::parse_x509_pem(pem.as_bytes()).unwrap();
        let cert = pem.parse_x509().unwrap();
        let cn = cert
            .subject()
            .iter_common_name()
            .next()
            .unwrap()
            .as_str()
            .unwrap()
            .to_owned();
        let sans = cert
            .subject_alternative_name()
            .unwrap()
            .unwrap()
            .value
            .general_names
            .iter()
            .map(|n| match n {
                x509_parser::extensions::GeneralName::DNSName(d) => d.to_string(),
                x509_parser::extensions::GeneralName::IPAddress(ip) => {
                    std::net::Ipv4Addr::new(ip[0], ip[1], ip[2], ip[3]).to_string()
                }
                other => format!("{other:?}"),
            })
            .collect();
        (cn, sans)
    }

    #[test]
    fn a_host_s_names_are_its_name_and_its_listening_addresses() {
        assert_eq!(
            alt_names(&lab(), "decode-pc"),
            ["decode-pc", "192.168.10.12"]
        );
    }

    #[test]
    fn a_lab_gets_a_ca_and_a_certificate_per_host_named_by_it_with_private_keys() {
        let dir = tempfile::tempdir().unwrap();
        let issued = issue(&lab(), dir.path(), None).unwrap();
        assert_eq!(issued.ca, Some(dir.path().join(CA_CERT)));
        assert_eq!(issued.hosts.len(), 4);
        let (cn, sans) = names_in(&host_cert(dir.path(), "robot-pc"));
        assert_eq!(cn, "robot-pc");
        assert_eq!(sans, ["robot-pc", "192.168.10.13"]);
        for key in [dir.path().join(CA_KEY), host_key(dir.path(), "robot-pc")] {
            let mode = std::fs::metadata(&key).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o600, "{}", key.display());
        }
        // a second run would replace the CA under every host: refused
        let e = issue(&lab(), dir.path(), None).unwrap_err().to_string();
        assert!(
            e.contains("already holds a lab CA") && e.contains("--renew"),
            "{e}"
        );
    }

    #[test]
    fn renewing_replaces_one_host_s_certificate_under_the_same_ca() {
        let dir = tempfile::tempdir().unwrap();
        issue(&lab(), dir.path(), None).unwrap();
        let ca = std::fs::read(dir.path().join(CA_CERT)).unwrap();
        let before = |h: &str| std::fs::read(host_cert(dir.path(), h)).unwrap();
        let (robot, amp) = (before("robot-pc"), before("amp-pc"));
        let renewed = issue(&lab(), dir.path(), Some("robot-pc")).unwrap();
        assert_eq!(renewed.ca, None);
        assert_eq!(renewed.hosts.len(), 1);
        assert_ne!(before("robot-pc"), robot);
        assert_eq!(before("amp-pc"), amp);
        assert_eq!(std::fs::read(dir.path().join(CA_CERT)).unwrap(), ca);
        let e = issue(&lab(), dir.path(), Some("intruder")).unwrap_err();
        assert!(
            e.to_string().contains("\"intruder\" is not in the lab"),
            "{e}"
        );
        let empty = tempfile::tempdir().unwrap();
        let e = issue(&lab(), empty.path(), Some("robot-pc")).unwrap_err();
        assert!(e.to_string().contains("ca.key: no such file"), "{e}");
    }

    fn files(ca: &Path, of: &Path, cert_host: &str, key_host: &str) -> aibmi_runtime::TlsFiles {
        aibmi_runtime::TlsFiles {
            ca: ca.join(CA_CERT),
            certificate: host_cert(of, cert_host),
            key: host_key(of, key_host),
        }
    }

    #[test]
    fn a_host_s_files_are_checked_for_their_ca_their_host_their_key_and_their_dates() {
        let (dir, other) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let (d, o) = (dir.path(), other.path());
        issue(&lab(), d, None).unwrap();
        issue(&lab(), o, None).unwrap();
        check_host_files(&files(d, d, "robot-pc", "robot-pc"), "robot-pc").unwrap();
        let refused = |tls: aibmi_runtime::TlsFiles, host: &str| {
            check_host_files(&tls, host).unwrap_err().to_string()
        };
        let e = refused(files(d, o, "robot-pc", "robot-pc"), "robot-pc");
        assert!(
            e.contains("robot-pc.pem: not signed by the lab's CA"),
            "{e}"
        );
        let e = refused(files(d, d, "amp-pc", "amp-pc"), "robot-pc");
        assert!(e.contains("made for host \"amp-pc\", not robot-pc"), "{e}");
        let e = refused(files(d, d, "robot-pc", "amp-pc"), "robot-pc");
        assert!(e.contains("amp-pc.key: not the key of"), "{e}");
        std::fs::remove_file(host_key(d, "robot-pc")).unwrap();
        let e = refused(files(d, d, "robot-pc", "robot-pc"), "robot-pc");
        assert!(e.contains("robot-pc.key: no such file"), "{e}");
        // a certificate that ran out yesterday, from the lab's own CA
        let ca_key = KeyPair::from_pem(&std::fs::read_to_string(d.join(CA_KEY)).unwrap()).unwrap();
        let issuer =
            Issuer::from_ca_cert_pem(&std::fs::read_to_string(d.join(CA_CERT)).unwrap(), ca_key)
                .unwrap();
        let key = KeyPair::generate().unwrap();
        let mut params = CertificateParams::new(vec!["robot-pc".to_string()]).unwrap();
        params
            .distinguished_name
            .push(DnType::CommonName, "robot-pc");
        let now = time::OffsetDateTime::now_utc();
        params.not_before = now - time::Duration::days(30);
        params.not_after = now - time::Duration::days(1);
        let cert = params.signed_by(&key, &issuer).unwrap();
        std::fs::write(host_cert(d, "robot-pc"), cert.pem()).unwrap();
        std::fs::write(host_key(d, "robot-pc"), key.serialize_pem()).unwrap();
        let e = refused(files(d, d, "robot-pc", "robot-pc"), "robot-pc");
        assert!(e.contains("robot-pc.pem: expired on"), "{e}");
    }
}
