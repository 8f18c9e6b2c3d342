/* tpf_formation: flight software of the TPF-I formation (scenarios/formation5.yaml). One
 * program serves the combiner (the formation leader: attitude on the array's rotation, the
 * formation's time reference, clock-sync replies and its attitude error over ISC) and the
 * collectors (clock sync to the leader, relative navigation from optical metrology + its beam
 * tracker or the S-band acquisition sensor, a 6-state Kalman filter, thruster formation control
 * with reference feed-forward, wheel attitude control pointing the metrology beam at the
 * combiner, momentum unloading). See tpf_formation.c for the command line. */
#ifndef TPF_FORMATION_H
#define TPF_FORMATION_H

#ifdef __cplusplus
extern "C" {
#endif

int tpf_formation_main(int argc, char** argv);

#ifdef __cplusplus
}
#endif

#endif /* TPF_FORMATION_H */
