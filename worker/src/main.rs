//! `worker --listen ADDR [--slots N]`: serves simulations to a coordinator over gRPC.
//! Binds loopback unless told otherwise.

use clap::Parser;
use lvcal_proto::v1::worker_server::{Worker, WorkerServer};
use lvcal_proto::v1::{InfoReply, InfoRequest};
use std::net::SocketAddr;
use tonic::{Request, Response, Status};

/// An lvcal worker.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// Address to listen on (host:port); port 0 picks a free one.
    #[arg(long, default_value = "127.0.0.1:50051")]
    listen: SocketAddr,
    /// Simulations run at once.
    #[arg(long, default_value_t = 1)]
    slots: u32,
}

#[derive(Debug)]
struct Service {
    slots: u32,
}

#[tonic::async_trait]
impl Worker for Service {
    async fn info(&self, _: Request<InfoRequest>) -> Result<Response<InfoReply>, Status> {
        Ok(Response::new(InfoReply {
            version: env!("CARGO_PKG_VERSION").to_string(),
            slots: self.slots,
            model_schema: lvcal_proto::MODEL_SCHEMA,
        }))
    }
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt().with_env_filter(tracing_subscriber::EnvFilter::from_default_env()).init();
    let args = Args::parse();
    let listener = tokio::net::TcpListener::bind(args.listen).await?;
    let addr = listener.local_addr()?;
    tracing::info!(%addr, slots = args.slots, "worker listening");
    println!("listening on {addr}");
    tonic::transport::Server::builder()
        .add_service(WorkerServer::new(Service { slots: args.slots }))
        .serve_with_incoming_shutdown(tonic::transport::server::TcpIncoming::from(listener), async {
            let _ = tokio::signal::ctrl_c().await;
        })
        .await?;
    Ok(())
}
