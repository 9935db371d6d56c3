// ViSP 3.5's own 4-point IBVS on its simulated free-flying camera, timed: the reference figure
// for issue 28's "free camera, projected: >= 10x ViSP's steps per second". Built against
// Debian's libvisp-dev by `make bench-visp` (never by `make test`), run by benches/speed.sh.
//
// The loop is ViSP's tutorial-ibvs-4pts.cpp without display: four points of a 0.2 m square,
// the interaction matrix at the current features, a constant gain, vpSimulatorCamera
// integrating the camera-frame twist at the given period. Every iteration projects the points,
// builds the features, computes the control law and moves the camera, as our loop does.
//
// Usage: ibvs_4pts [STEPS [RATE_HZ]]   (default 4800 steps at 120 Hz: 40 s, Experiment 1's)
// Prints: `visp steps S seconds T steps_per_s R final_error E iterations_to_1e-3 N`.

#include <cstdio>
#include <cstdlib>

#include <visp3/core/vpTime.h>
#include <visp3/robot/vpSimulatorCamera.h>
#include <visp3/visual_features/vpFeatureBuilder.h>
#include <visp3/vs/vpServo.h>

int main(int argc, char **argv)
{
  const long steps = argc > 1 ? std::atol(argv[1]) : 4800;
  const double rate = argc > 2 ? std::atof(argv[2]) : 120.0;
  if (steps <= 0 || !(rate > 0.0)) {
    std::fprintf(stderr, "usage: ibvs_4pts [STEPS > 0 [RATE_HZ > 0]]\n");
    return 2;
  }
  vpHomogeneousMatrix cdMo(0, 0, 0.75, 0, 0, 0);
  vpHomogeneousMatrix cMo(0.15, -0.1, 1., vpMath::rad(10), vpMath::rad(-10), vpMath::rad(50));

  vpPoint point[4];
  point[0].setWorldCoordinates(-0.1, -0.1, 0);
  point[1].setWorldCoordinates(0.1, -0.1, 0);
  point[2].setWorldCoordinates(0.1, 0.1, 0);
  point[3].setWorldCoordinates(-0.1, 0.1, 0);

  vpServo task;
  task.setServo(vpServo::EYEINHAND_CAMERA);
  task.setInteractionMatrixType(vpServo::CURRENT);
  task.setLambda(0.5);

  vpFeaturePoint p[4], pd[4];
  for (unsigned int i = 0; i < 4; i++) {
    point[i].track(cdMo);
    vpFeatureBuilder::create(pd[i], point[i]);
    point[i].track(cMo);
    vpFeatureBuilder::create(p[i], point[i]);
    task.addFeature(p[i], pd[i]);
  }

  vpSimulatorCamera robot;
  robot.setSamplingTime(1.0 / rate);
  vpHomogeneousMatrix wMc, wMo;
  robot.getPosition(wMc);
  wMo = wMc * cMo;

  long converged_at = -1;
  double error = 0.0;
  const double started = vpTime::measureTimeMs();
  for (long k = 0; k < steps; k++) {
    robot.getPosition(wMc);
    cMo = wMc.inverse() * wMo;
    for (unsigned int i = 0; i < 4; i++) {
      point[i].track(cMo);
      vpFeatureBuilder::create(p[i], point[i]);
    }
    vpColVector v = task.computeControlLaw();
    robot.setVelocity(vpRobot::CAMERA_FRAME, v);
    error = task.getError().sumSquare();
    if (converged_at < 0 && error < 1e-6) {
      converged_at = k + 1;
    }
  }
  const double seconds = (vpTime::measureTimeMs() - started) / 1e3;
  std::printf("visp steps %ld seconds %.6f steps_per_s %.0f final_error %.3e iterations_to_1e-3 %ld\n",
              steps, seconds, steps / seconds, error, converged_at);
  return 0;
}
