/* A program that is not spikeservo: Eclipse Cyclone DDS's C API, with its types generated from
 * idl/ by Cyclone's idlc at build time. It joins a running spikeservo set (the services on the
 * spikeservo_loopback_udp profile) as a foreign user would, with docs/interop.md as its only guide:
 *
 *   cyclone_client episode --domain D --id N --steps S --seed X --pose x y z --source expert|external
 *       requests an episode, reads every State of it (answering each with an EXTERNAL Command when
 *       the source is external), waits for its EpisodeStatus and prints one JSON line;
 *   cyclone_client select --domain D
 *       reads the latched SourceSelect and prints it as one JSON line.
 *
 * Exit 0 on success, 1 with a message on stderr. tests/interop_test.cpp runs it. */
#include "spikeservo/msg/Command.h"
#include "spikeservo/msg/EpisodeRequest.h"
#include "spikeservo/msg/EpisodeStatus.h"
#include "spikeservo/msg/SourceSelect.h"
#include "spikeservo/msg/State.h"

#include <dds/dds.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { SOURCE_EXPERT = 1, SOURCE_EXTERNAL = 3, EVENT_FINISHED = 2, OUTCOME_COMPLETED = 1 };

static void fail(const char* what) {
  fprintf(stderr, "cyclone_client: %s\n", what);
  exit(1);
}

/* The one step the IDL does not say: Fast DDS registers ROS 2's type names (fastddsgen -typeros2),
 * idlc its own. The descriptor is copied with the name the services use. */
static dds_entity_t topic(dds_entity_t pp, const dds_topic_descriptor_t* desc, const char* ros2_type_name,
                          const char* topic_name) {
  dds_topic_descriptor_t* d = malloc(sizeof *d);
  memcpy(d, desc, sizeof *d); /* most members are const: copied, not assigned */
  d->m_typename = ros2_type_name;
  dds_entity_t t = dds_create_topic(pp, d, topic_name, NULL, NULL);
  if (t < 0) fail(dds_strretcode(t));
  return t;  /* `d` lives as long as the process: the topic keeps pointing at it */
}

/* QoS as docs/interop.md gives it per topic. */
static dds_qos_t* qos(int transient_local, int depth) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(q, transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  if (depth > 0) {
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
  } else {
    dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  }
  return q;
}

static void wait_matched(dds_entity_t e, int is_writer, const char* what) {
  for (int i = 0; i < 6000; ++i) { /* 60 s: discovery on a loaded machine */
    uint32_t n = 0;
    if (is_writer) {
      dds_publication_matched_status_t s;
      dds_get_publication_matched_status(e, &s);
      n = s.current_count;
    } else {
      dds_subscription_matched_status_t s;
      dds_get_subscription_matched_status(e, &s);
      n = s.current_count;
    }
    if (n > 0) return;
    dds_sleepfor(DDS_MSECS(10));
  }
  fprintf(stderr, "cyclone_client: nothing matched %s within 60 s\n", what);
  exit(1);
}

static const char* arg(int argc, char** argv, const char* name, int offset) {
  for (int i = 1; i + offset < argc; ++i) {
    if (strcmp(argv[i], name) == 0) return argv[i + offset];
  }
  fprintf(stderr, "cyclone_client: missing %s\n", name);
  exit(1);
}

static int episode(dds_entity_t pp, int argc, char** argv) {
  const uint32_t id = (uint32_t)strtoul(arg(argc, argv, "--id", 1), NULL, 10);
  const uint32_t steps = (uint32_t)strtoul(arg(argc, argv, "--steps", 1), NULL, 10);
  const uint64_t seed = strtoull(arg(argc, argv, "--seed", 1), NULL, 10);
  const int external = strcmp(arg(argc, argv, "--source", 1), "external") == 0;

  dds_qos_t* stream = qos(0, 0);
  dds_qos_t* request = qos(0, 16);
  dds_qos_t* events = qos(1, 16);
  dds_entity_t state_reader = dds_create_reader(
      pp, topic(pp, &spikeservo_msg_State_desc, "spikeservo::msg::dds_::State_", "rt/spikeservo/state"), stream, NULL);
  dds_entity_t status_reader = dds_create_reader(
      pp, topic(pp, &spikeservo_msg_EpisodeStatus_desc, "spikeservo::msg::dds_::EpisodeStatus_", "rt/spikeservo/episode_status"),
      events, NULL);
  dds_entity_t request_writer = dds_create_writer(
      pp, topic(pp, &spikeservo_msg_EpisodeRequest_desc, "spikeservo::msg::dds_::EpisodeRequest_", "rt/spikeservo/episode_request"),
      request, NULL);
  dds_entity_t command_writer = 0;
  if (external) {
    command_writer = dds_create_writer(
        pp, topic(pp, &spikeservo_msg_Command_desc, "spikeservo::msg::dds_::Command_", "rt/spikeservo/command"), stream, NULL);
  }
  if (state_reader < 0 || status_reader < 0 || request_writer < 0 || command_writer < 0) fail("cannot create endpoints");
  wait_matched(state_reader, 0, "the State reader");
  wait_matched(status_reader, 0, "the EpisodeStatus reader");
  wait_matched(request_writer, 1, "the EpisodeRequest writer");
  if (external) wait_matched(command_writer, 1, "the Command writer");

  spikeservo_msg_EpisodeRequest r;
  memset(&r, 0, sizeof r);
  r.episode_id = id;
  r.seed = seed;
  r.p0_w.x = strtod(arg(argc, argv, "--pose", 1), NULL);
  r.p0_w.y = strtod(arg(argc, argv, "--pose", 2), NULL);
  r.p0_w.z = strtod(arg(argc, argv, "--pose", 3), NULL);
  r.num_steps = steps;
  r.source = external ? SOURCE_EXTERNAL : SOURCE_EXPERT;
  if (dds_write(request_writer, &r) < 0) fail("cannot write the EpisodeRequest");
  dds_time_t last_request = dds_time();

  uint32_t states = 0, external_steps = 0, last_step = 0;
  int terminal_seen = 0, finished = 0;
  double final_p[3] = {0, 0, 0};
  spikeservo_msg_EpisodeStatus done;
  memset(&done, 0, sizeof done);
  /* Samples are taken into buffers of our own, which Cyclone deserializes into. */
  void* state_buf[1];
  void* status_buf[1];
  state_buf[0] = spikeservo_msg_State__alloc();
  status_buf[0] = spikeservo_msg_EpisodeStatus__alloc();
  dds_sample_info_t info[1];
  const dds_time_t deadline = dds_time() + DDS_SECS(120);
  while ((!terminal_seen || !finished) && dds_time() < deadline) {
    int got = 0;
    while (dds_take(state_reader, state_buf, info, 1, 1) > 0) {
      got = 1;
      const spikeservo_msg_State* s = state_buf[0];
      if (!info[0].valid_data || s->episode_id != id) continue;
      ++states;
      last_step = s->step;
      if (s->active_source == SOURCE_EXTERNAL) ++external_steps;
      if (s->terminal) {
        terminal_seen = 1;
        final_p[0] = s->p_w.x;
        final_p[1] = s->p_w.y;
        final_p[2] = s->p_w.z;
      } else if (external) {
        spikeservo_msg_Command c;
        memset(&c, 0, sizeof c);
        c.episode_id = id;
        c.step = s->step;
        c.source = SOURCE_EXTERNAL;
        c.v_w.x = 0.1;
        if (dds_write(command_writer, &c) < 0) fail("cannot write a Command");
      }
    }
    while (dds_take(status_reader, status_buf, info, 1, 1) > 0) {
      got = 1;
      const spikeservo_msg_EpisodeStatus* e = status_buf[0];
      if (info[0].valid_data && e->episode_id == id && e->event == EVENT_FINISHED) {
        finished = 1;
        done = *e;
      }
    }
    /* The request is volatile: written before physics matched it, it is lost. As docs/interop.md
     * says, write it again every second until the episode shows up; physics ignores a repeat of
     * the running episode and refuses one of an episode that already ran. */
    if (states == 0 && !finished && dds_time() - last_request > DDS_SECS(1)) {
      if (dds_write(request_writer, &r) < 0) fail("cannot write the EpisodeRequest again");
      last_request = dds_time();
    }
    if (!got) dds_sleepfor(DDS_MSECS(1));
  }
  if (!terminal_seen || !finished) fail("the episode did not end within 120 s");
  printf("{\"states\":%u,\"last_step\":%u,\"external_steps\":%u,\"terminal_p_w\":[%.17g,%.17g,%.17g],"
         "\"final_p_w\":[%.17g,%.17g,%.17g],\"completed\":%s,\"steps_completed\":%u,\"missed_deadlines\":%u}\n",
         states, last_step, external_steps, final_p[0], final_p[1], final_p[2], done.final_p_w.x, done.final_p_w.y,
         done.final_p_w.z, done.outcome == OUTCOME_COMPLETED ? "true" : "false", done.steps_completed,
         done.missed_deadlines);
  return 0;
}

static int select_source(dds_entity_t pp) {
  dds_qos_t* latched = qos(1, 1);
  dds_entity_t reader = dds_create_reader(
      pp, topic(pp, &spikeservo_msg_SourceSelect_desc, "spikeservo::msg::dds_::SourceSelect_", "rt/spikeservo/source_select"),
      latched, NULL);
  if (reader < 0) fail("cannot create the SourceSelect reader");
  void* buf[1];
  buf[0] = spikeservo_msg_SourceSelect__alloc();
  dds_sample_info_t info[1];
  const dds_time_t deadline = dds_time() + DDS_SECS(60);
  while (dds_time() < deadline) {
    if (dds_take(reader, buf, info, 1, 1) > 0 && info[0].valid_data) {
      const spikeservo_msg_SourceSelect* s = buf[0];
      printf("{\"source\":%u,\"episode_id\":%u,\"effective_step\":%lld,\"requested_by\":\"%s\"}\n", s->source,
             s->episode_id, (long long)s->effective_step, s->requested_by);
      return 0;
    }
    dds_sleepfor(DDS_MSECS(5));
  }
  fail("no SourceSelect within 60 s");
  return 1;
}

int main(int argc, char** argv) {
  if (argc < 2) fail("usage: cyclone_client episode|select --domain D ...");
  const dds_entity_t pp = dds_create_participant((dds_domainid_t)atoi(arg(argc, argv, "--domain", 1)), NULL, NULL);
  if (pp < 0) fail(dds_strretcode(pp));
  const int rc = strcmp(argv[1], "episode") == 0 ? episode(pp, argc, argv)
                 : strcmp(argv[1], "select") == 0 ? select_source(pp)
                                                  : (fail("unknown mode"), 1);
  dds_delete(pp);
  return rc;
}
