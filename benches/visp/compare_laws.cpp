// ViSP 3.5's own visual-servo laws on its simulated free-flying camera, from ViSP's 4-point
// benchmark start: the reference that issue 29's laws are checked against
// (crates/dmp-ibvs-control/tests/visp_four_points.rs reads this program's output). Built
// against Debian's libvisp-dev by `make visp-compare`, never by `make test`.
//
// The setting is ViSP's tutorial-ibvs-4pts-plotter.cpp (doc/tutorial/visual-servo/
// tutorial-boost-vs.dox): a 0.2 m square of four points, cdMo = (0, 0, 0.75, 0, 0, 0),
// cMo = (0.15, -0.1, 1, 10°, -10°, 50°) (translation, then θu), vpSimulatorCamera at 40 ms
// with its own velocity saturation, the loop stopped when the task error's sum of squares
// falls below 1e-4 (the count printed is ViSP's `iter`: the commands sent before that one).
//
// Cases (each with a constant gain 0.5 and ViSP's tutorial adaptive gain (4, 0.4, 30)):
//   ibvs_current  4 vpFeaturePoints, vpServo::CURRENT (each point's true depth)
//   ibvs_desired  the same, vpServo::DESIRED
//   ibvs_mean     the same, vpServo::MEAN
//   pbvs          vpFeatureTranslation(cdMc) + vpFeatureThetaU(cdRc)
//   2.5d          the object origin's vpFeaturePoint, log(Z/Z*), vpFeatureThetaU(cdRc)
//                 (ViSP's servoSimuPoint2DhalfCamVelocity2.cpp)
// Prints one line per case: `case NAME gain constant|adaptive iterations N v0 V1 .. V6`
// (v0: the first command, before saturation).

#include <cmath>
#include <cstdio>
#include <string>

#include <visp3/vs/vpAdaptiveGain.h>
#include <visp3/robot/vpSimulatorCamera.h>
#include <visp3/visual_features/vpFeatureBuilder.h>
#include <visp3/visual_features/vpFeatureThetaU.h>
#include <visp3/visual_features/vpFeatureTranslation.h>
#include <visp3/visual_features/vpGenericFeature.h>
#include <visp3/vs/vpServo.h>

namespace {

const int max_iterations = 2000;

struct Scene {
  vpHomogeneousMatrix cdMo;
  vpHomogeneousMatrix cMo;
  vpPoint point[4];
  vpPoint origin;
  // Parentheses, not braces: a brace list would take vpHomogeneousMatrix's list constructor.
  Scene() : cdMo(0, 0, 0.75, 0, 0, 0), cMo(0.15, -0.1, 1., vpMath::rad(10), vpMath::rad(-10), vpMath::rad(50))
  {
    point[0].setWorldCoordinates(-0.1, -0.1, 0);
    point[1].setWorldCoordinates(0.1, -0.1, 0);
    point[2].setWorldCoordinates(0.1, 0.1, 0);
    point[3].setWorldCoordinates(-0.1, 0.1, 0);
    origin.setWorldCoordinates(0, 0, 0);
  }
};

// An eye-in-hand task with the interaction matrix `type` and the constant or the adaptive gain.
void configure(vpServo &task, vpServo::vpServoIteractionMatrixType type, bool adaptive)
{
  task.setServo(vpServo::EYEINHAND_CAMERA);
  task.setInteractionMatrixType(type);
  if (adaptive) {
    vpAdaptiveGain lambda(4, 0.4, 30);
    task.setLambda(lambda);
  }
  else {
    task.setLambda(0.5);
  }
}

void print(const char *name, bool adaptive, int iterations, const vpColVector &v0)
{
  std::printf("case %s gain %s iterations %d v0", name, adaptive ? "adaptive" : "constant", iterations);
  for (unsigned int i = 0; i < 6; i++)
    std::printf(" %.17g", v0[i]);
  std::printf("\n");
}

// Runs the loop: `update(cMo)` rebuilds the features, then the law's command moves the camera.
template <typename Update> void servo(const char *name, bool adaptive, vpServo &task, Scene &scene, Update update)
{
  vpSimulatorCamera robot;
  robot.setSamplingTime(0.040);
  vpHomogeneousMatrix wMc, wMo;
  robot.getPosition(wMc);
  wMo = wMc * scene.cMo;
  vpColVector v0;
  int iter = 0;
  for (; iter < max_iterations; iter++) {
    robot.getPosition(wMc);
    vpHomogeneousMatrix cMo = wMc.inverse() * wMo;
    update(cMo);
    vpColVector v = task.computeControlLaw();
    if (iter == 0)
      v0 = v;
    robot.setVelocity(vpRobot::CAMERA_FRAME, v);
    if (task.getError().sumSquare() < 0.0001)
      break;
  }
  print(name, adaptive, iter, v0);
}

void ibvs(const char *name, vpServo::vpServoIteractionMatrixType type, bool adaptive)
{
  Scene scene;
  vpServo task;
  configure(task, type, adaptive);
  vpFeaturePoint p[4], pd[4];
  for (unsigned int i = 0; i < 4; i++) {
    scene.point[i].track(scene.cdMo);
    vpFeatureBuilder::create(pd[i], scene.point[i]);
    scene.point[i].track(scene.cMo);
    vpFeatureBuilder::create(p[i], scene.point[i]);
    task.addFeature(p[i], pd[i]);
  }
  servo(name, adaptive, task, scene, [&](const vpHomogeneousMatrix &cMo) {
    for (unsigned int i = 0; i < 4; i++) {
      scene.point[i].track(cMo);
      vpFeatureBuilder::create(p[i], scene.point[i]);
    }
  });
}

void pbvs(bool adaptive)
{
  Scene scene;
  vpServo task;
  configure(task, vpServo::CURRENT, adaptive);
  vpHomogeneousMatrix cdMc = scene.cdMo * scene.cMo.inverse();
  vpFeatureTranslation t(vpFeatureTranslation::cdMc);
  vpFeatureThetaU tu(vpFeatureThetaU::cdRc);
  t.buildFrom(cdMc);
  tu.buildFrom(cdMc);
  task.addFeature(t);
  task.addFeature(tu);
  servo("pbvs", adaptive, task, scene, [&](const vpHomogeneousMatrix &cMo) {
    vpHomogeneousMatrix cdMc = scene.cdMo * cMo.inverse();
    t.buildFrom(cdMc);
    tu.buildFrom(cdMc);
  });
}

void two_half_d(bool adaptive)
{
  Scene scene;
  vpServo task;
  configure(task, vpServo::CURRENT, adaptive);
  vpPoint origin_d = scene.origin;
  origin_d.track(scene.cdMo);
  scene.origin.track(scene.cMo);
  vpFeaturePoint p, pd;
  vpFeatureBuilder::create(p, scene.origin);
  vpFeatureBuilder::create(pd, origin_d);
  vpGenericFeature log_z(1);
  vpFeatureThetaU tu(vpFeatureThetaU::cdRc);
  auto build = [&](const vpHomogeneousMatrix &cMo) {
    scene.origin.track(cMo);
    vpFeatureBuilder::create(p, scene.origin);
    log_z.set_s(std::log(scene.origin.get_Z() / origin_d.get_Z()));
    vpMatrix l_log_z(1, 6);
    l_log_z[0][2] = -1 / p.get_Z();
    l_log_z[0][3] = -p.get_y();
    l_log_z[0][4] = p.get_x();
    log_z.setInteractionMatrix(l_log_z);
    tu.buildFrom(scene.cdMo * cMo.inverse());
  };
  build(scene.cMo);
  task.addFeature(p, pd);
  task.addFeature(log_z);
  task.addFeature(tu);
  servo("2.5d", adaptive, task, scene, build);
}

} // namespace

int main()
{
  for (bool adaptive : {false, true}) {
    ibvs("ibvs_current", vpServo::CURRENT, adaptive);
    ibvs("ibvs_desired", vpServo::DESIRED, adaptive);
    ibvs("ibvs_mean", vpServo::MEAN, adaptive);
    pbvs(adaptive);
    two_half_d(adaptive);
  }
  return 0;
}
