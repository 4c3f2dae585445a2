//! The cluster set-up on loopback: a learner serving TLS (`--tls-cert`, `--tls-key`) and
//! requiring a bearer token (`WINDFARM_TOKEN`). Actors with the right CA and token train the run to
//! its end with exact counts; a client with a wrong CA, without TLS or with a wrong token is
//! refused with an error that says why, and the learner goes on serving the others.
//!
//! The certificates are made at test time (rcgen): a CA, the learner's certificate for
//! `localhost` and 127.0.0.1 signed by it, and a second CA that signed nothing the learner has.

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::demos::DemoSet;
use integration_tests::python::{installed_package, PythonProcess};
use integration_tests::{
    finished_fields, run_bounded, scratch_dir, test_config, workspace_binary, ActorProcess,
    LearnerProcess,
};
use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, IsCa, Issuer, KeyPair,
};

const TOKEN: &str = "tls-test-token";

/// The PEM files of the test: `ca.pem`, `learner.pem`, `learner.key`, `other-ca.pem`.
struct Pki {
    ca: PathBuf,
    cert: PathBuf,
    key: PathBuf,
    other_ca: PathBuf,
}

/// A distinguished name of one common name (every certificate needs its own: a leaf whose
/// issuer name equals its subject name counts as self-signed).
fn named(common_name: &str) -> DistinguishedName {
    let mut name = DistinguishedName::new();
    name.push(DnType::CommonName, common_name);
    name
}

fn certificate_authority(common_name: &str) -> (String, Issuer<'static, KeyPair>) {
    let key = KeyPair::generate().expect("CA key");
    let mut params = CertificateParams::new(Vec::<String>::new()).expect("CA params");
    params.distinguished_name = named(common_name);
    params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    let pem = params.self_signed(&key).expect("CA certificate").pem();
    (pem, Issuer::new(params, key))
}

fn make_pki(dir: &Path) -> Pki {
    let (ca_pem, issuer) = certificate_authority("windfarm test CA");
    let key = KeyPair::generate().expect("learner key");
    let mut params = CertificateParams::new(vec!["localhost".to_string(), "127.0.0.1".to_string()])
        .expect("learner params");
    params.distinguished_name = named("learner");
    let cert = params
        .signed_by(&key, &issuer)
        .expect("learner certificate");
    let (other_pem, _) = certificate_authority("another CA");
    let pki = Pki {
        ca: dir.join("ca.pem"),
        cert: dir.join("learner.pem"),
        key: dir.join("learner.key"),
        other_ca: dir.join("other-ca.pem"),
    };
    for (path, text) in [
        (&pki.ca, ca_pem),
        (&pki.cert, cert.pem()),
        (&pki.key, key.serialize_pem()),
        (&pki.other_ca, other_pem),
    ] {
        std::fs::write(path, text).expect("write PEM");
    }
    pki
}

/// `actor ARGS` with `envs`, bounded; its exit status and stderr.
fn actor(args: &[&str], envs: &[(&str, &str)]) -> (bool, String) {
    let binary = workspace_binary("actor");
    let output = run_bounded(
        binary.to_str().expect("UTF-8 path"),
        args,
        envs,
        Duration::from_secs(60),
    );
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// Calls `Status` through `windfarm_gym`'s channel over TLS trusting `ca`; whether it succeeded,
/// and what it printed.
fn python_status(endpoint: &str, ca: &Path) -> (bool, String) {
    let script = "import sys\n\
        from windfarm_gym import _stubs\n\
        from windfarm_gym.connection import open_channel\n\
        try:\n\
        \x20   channel = open_channel(sys.argv[1], ready_timeout_s=5, tls_ca=sys.argv[2])\n\
        except ConnectionError as error:\n\
        \x20   sys.exit(f'refused: {error}')\n\
        stubs = _stubs.load()\n\
        reply = stubs.learner_grpc.LearnerStub(channel).Status(stubs.learner_pb2.StatusRequest())\n\
        print('phase', reply.phase)\n";
    let site = installed_package().display().to_string();
    let exit = PythonProcess::start(
        &["-c", script, endpoint, path(ca)],
        Path::new("/"),
        &[("PYTHONPATH", &site), ("WINDFARM_TOKEN", TOKEN)],
    )
    .wait(Duration::from_secs(60));
    (
        exit.status.success(),
        format!("{}{}", exit.stdout, exit.stderr),
    )
}

/// A client that must be refused: its case (`<sub-command>, <what is wrong>`), its extra
/// arguments, its environment, and what its error must say.
type Refusal<'a> = (
    &'a str,
    &'a [&'a str],
    &'a [(&'a str, &'a str)],
    &'a [&'a str],
);

fn path(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

#[test]
fn tls_and_token_admit_the_right_clients_and_refuse_the_others() {
    let scratch = scratch_dir("tls");
    let pki = make_pki(&scratch);
    // Long enough (tens of seconds) for every refused client to try while the good ones train.
    let config = test_config("compose");
    let mut learner = LearnerProcess::start_with_env(
        &[
            "train",
            "--config",
            path(&config),
            "--listen",
            "127.0.0.1:0",
            "--tls-cert",
            path(&pki.cert),
            "--tls-key",
            path(&pki.key),
            // The actors share the two cores: one libtorch thread (OpenMP spins otherwise).
            "--threads",
            "1",
        ],
        Some(&scratch),
        &[("WINDFARM_TOKEN", TOKEN)],
    );
    let endpoint = learner.endpoint();
    let by_name = format!("https://localhost:{}", learner.addr.port());
    let right = [
        ("WINDFARM_TOKEN", TOKEN),
        ("WINDFARM_TLS_CA", path(&pki.ca)),
    ];

    // Two actors with the right CA and token train; one dials the learner by name.
    let mut good = [
        ActorProcess::start_with_env(&endpoint, "tls-a", &right),
        ActorProcess::start_with_env(&by_name, "tls-b", &right),
    ];

    // Meanwhile, the wrong clients are refused, each with its reason; a worker with the wrong CA
    // or token gives up at once instead of retrying for ever.
    let guess = ("WINDFARM_TOKEN", "guess");
    let other_ca = ["--tls-ca", path(&pki.other_ca)];
    let refused: [Refusal; 6] = [
        (
            "status, wrong CA",
            &other_ca,
            &[right[0]],
            &["TLS handshake", "certificate"],
        ),
        ("status, no TLS", &[], &[right[0]], &["--tls-ca"]),
        (
            "status, wrong token",
            &[],
            &[guess, right[1]],
            &["wrong bearer token"],
        ),
        (
            "status, no token",
            &[],
            &[right[1]],
            &["requires a bearer token"],
        ),
        ("work, wrong CA", &other_ca, &[right[0]], &["TLS handshake"]),
        (
            "work, wrong token",
            &[],
            &[guess, right[1]],
            &["refused registration: wrong bearer token"],
        ),
    ];
    for (case, extra, envs, reasons) in refused {
        let command = case.split(',').next().expect("the sub-command");
        let mut args = vec![command, "--learner", &endpoint];
        args.extend_from_slice(extra);
        let (ok, stderr) = actor(&args, envs);
        assert!(
            !ok && reasons.iter().all(|r| stderr.contains(r)),
            "{case}: refused, saying {reasons:?}: {stderr}"
        );
    }
    // The Python package (grpc.ssl_channel_credentials): the right CA is answered, another refused.
    let (ok, out) = python_status(&endpoint, &pki.ca);
    assert!(
        ok && out.contains("phase"),
        "Python with the right CA: {out}"
    );
    let (ok, out) = python_status(&endpoint, &pki.other_ca);
    assert!(
        !ok && out.contains("over TLS with the CA"),
        "Python with a wrong CA: {out}"
    );
    // The right client is answered all along.
    let (ok, stderr) = actor(&["status", "--learner", &endpoint], &right);
    assert!(ok, "right CA and token: {stderr}");

    let line = learner
        .wait_for_line("run finished:", Duration::from_secs(240))
        .expect("the run finishes over TLS");
    let fields = finished_fields(&line);
    let demos =
        DemoSet::read(&scratch.join("runs/compose/demos/demos.bin")).expect("demonstrations");
    assert_eq!(
        fields["transitions"],
        demos.steps() as u64 + fields["env_steps"],
        "transitions = demonstration steps + online steps"
    );
    assert_eq!(fields["batches_rejected"], 0, "{fields:?}");
    for actor in &mut good {
        assert!(
            actor
                .wait_exit(Duration::from_secs(30))
                .is_some_and(|s| s.success()),
            "the good actors leave when the run is over"
        );
    }
}
