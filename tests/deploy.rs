//! The Kubernetes manifests and the container build (deploy/): no cluster runs here, so these
//! check that the manifests are well-formed and agree with each other and with the binaries —
//! ports, labels, the Service name the coordinator resolves, every flag, the job file.

use lvcal::root;
use std::process::Command;
use yaml_rust2::{Yaml, YamlLoader};

fn documents(file: &str) -> Vec<Yaml> {
    let text = std::fs::read_to_string(root().join("deploy/k8s").join(file)).unwrap();
    YamlLoader::load_from_str(&text).unwrap_or_else(|e| panic!("{file}: {e}"))
}

fn kind<'a>(docs: &'a [Yaml], kind: &str) -> &'a Yaml {
    docs.iter().find(|d| d["kind"].as_str() == Some(kind)).unwrap_or_else(|| panic!("no {kind}"))
}

fn strings(y: &Yaml) -> Vec<String> {
    y.as_vec().unwrap().iter().map(|v| v.as_str().expect("a string").to_string()).collect()
}

/// The long flags a binary's `--help` lists.
fn flags(binary: &str) -> String {
    let out = Command::new(root().join("target/release").join(binary)).arg("--help").output().unwrap();
    String::from_utf8(out.stdout).unwrap()
}

fn assert_flags_exist(binary: &str, args: &[String]) {
    let help = flags(binary);
    for a in args.iter().filter(|a| a.starts_with("--")) {
        assert!(help.contains(&format!("{a} ")) || help.contains(&format!("{a}\n")), "{binary} has no flag {a}");
    }
}

#[test]
fn the_worker_manifest_agrees_with_its_service_and_the_binary() {
    let docs = documents("workers.yaml");
    let (service, deployment) = (kind(&docs, "Service"), kind(&docs, "Deployment"));
    assert_eq!(service["spec"]["clusterIP"].as_str(), Some("None"), "a headless Service resolves to every pod");
    let pod = &deployment["spec"]["template"];
    for (k, v) in service["spec"]["selector"].as_hash().unwrap() {
        assert_eq!(&pod["metadata"]["labels"][k.as_str().unwrap()], v, "the Service selects the worker pods");
        assert_eq!(&deployment["spec"]["selector"]["matchLabels"][k.as_str().unwrap()], v);
    }
    let container = &pod["spec"]["containers"][0];
    let args = strings(&container["args"]);
    assert_flags_exist("worker", &args);
    let listen = &args[args.iter().position(|a| a == "--listen").unwrap() + 1];
    assert!(listen.starts_with("0.0.0.0:"), "pods are reached from other pods: {listen}");
    let port: i64 = listen.rsplit(':').next().unwrap().parse().unwrap();
    assert_eq!(container["ports"][0]["containerPort"].as_i64(), Some(port));
    assert_eq!(service["spec"]["ports"][0]["port"].as_i64(), Some(port));
    assert_eq!(service["spec"]["ports"][0]["targetPort"], container["ports"][0]["name"]);
    assert_eq!(container["readinessProbe"]["grpc"]["port"].as_i64(), Some(port), "the worker serves gRPC health");
}

#[test]
fn the_coordinator_job_finds_the_workers_and_reads_a_valid_job_file() {
    let workers = documents("workers.yaml");
    let service = kind(&workers, "Service");
    let docs = documents("coordinator.yaml");
    let (config, job) = (kind(&docs, "ConfigMap"), kind(&docs, "Job"));
    let container = &job["spec"]["template"]["spec"]["containers"][0];
    let args = strings(&container["args"]);
    assert_flags_exist("coordinator", &args);
    let arg = |flag: &str| args[args.iter().position(|a| a == flag).unwrap_or_else(|| panic!("no {flag}")) + 1].clone();
    let dns = format!(
        "{}:{}",
        service["metadata"]["name"].as_str().unwrap(),
        service["spec"]["ports"][0]["port"].as_i64().unwrap()
    );
    assert_eq!(arg("--workers-dns"), dns);
    // The job file comes from the ConfigMap at the path the coordinator is given.
    let volume = job["spec"]["template"]["spec"]["volumes"]
        .as_vec()
        .unwrap()
        .iter()
        .find(|v| v["configMap"]["name"] == config["metadata"]["name"]);
    let mount =
        container["volumeMounts"].as_vec().unwrap().iter().find(|m| m["name"] == volume.unwrap()["name"]).unwrap();
    let (dir, file) = arg("--job").rsplit_once('/').map(|(d, f)| (d.to_string(), f.to_string())).unwrap();
    assert_eq!(mount["mountPath"].as_str(), Some(dir.as_str()));
    // That job is valid against the examples the image ships (/opt/lvcal/examples).
    let text =
        config["data"][file.as_str()].as_str().unwrap().replace("/opt/lvcal/", &format!("{}/", root().display()));
    let path = lvcal::scratch("deploy-k8s").join("job.json");
    std::fs::write(&path, text).unwrap();
    lvcal_coordinator::job::load(&path).unwrap_or_else(|e| panic!("the ConfigMap's job: {e}"));
    let dockerfile = std::fs::read_to_string(root().join("deploy/Dockerfile")).unwrap();
    assert!(
        dockerfile.contains("/opt/lvcal/examples")
            && dockerfile.contains("coordinator")
            && dockerfile.contains("worker")
    );
    let image = |c: &Yaml| c["image"].as_str().unwrap().to_string();
    assert_eq!(image(container), image(&kind(&workers, "Deployment")["spec"]["template"]["spec"]["containers"][0]));
}
