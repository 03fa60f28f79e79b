#include "node/snn_learner_node.hpp"

int main(int argc, char** argv) {
  return spikeservo::run_main([&] {
    CLI::App app{"spikeservo snn_learner: trains the SNN by imitation of the expert (seed paper Algorithm 1)"};
    spikeservo::ServiceOptions options;
    spikeservo::learner::LearnerRunOptions run;
    spikeservo::add_service_options(app, options, "snn_learner");
    app.add_flag("--resume", run.resume, "continue the run in the run directory from its last checkpoint");
    app.add_option("--run-dir", run.run_dir, "where checkpoints/ and train_log.jsonl go (default: config run_dir, "
                                             "$SPIKESERVO_RUN_DIR, ./run)");
    app.add_option("--episodes", run.episodes, "episodes to train (default: config episodes, 1000)");
    app.add_option("--dagger", run.dagger_beta, "probability that the SNN flies (DAgger beta), 0..1");
    app.add_option("--workers", run.workers,
                   "worker sets to drive (namespaces w1..wN; 1 = the learner's own namespace, none by default)")
        ->check(CLI::Range(1U, spikeservo::learner::kMaxWorkers));
    CLI11_PARSE(app, argc, argv);
    return spikeservo::learner::run_learner_node(options, run);
  });
}
